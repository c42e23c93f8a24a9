"""
Three players: two pursuers and an evader
=========================================

The built-in ``two-pursuers`` game has three players, each with its own cost (general-sum, not
zero-sum): two pursuers ``p1`` and ``p2`` and an evader ``e``, whose sensor also picks up the
first pursuer's thrust. There is no value bracket here; instead each profile of strategies is
certified by its NashConv, the sum over the players of what each gains by deviating alone
(:func:`beliefgames.nash_conv`, DESIGN §8). A profile is an ε-Nash equilibrium with ε the largest
single gain.

Run it on its own with ``python examples/plot_three_players.py`` (about a second).
"""

# %%
# The game and the growth of full-order beliefs
# ---------------------------------------------
# A full-order best response of player i carries the beliefs of the two others, so its order is
# n + q_j + q_k: with three players the orders grow like a tribonacci sequence. Three rounds
# already reach order 176.

import matplotlib.pyplot as plt

import beliefgames as bg
from beliefgames.examples import EXAMPLES

game = EXAMPLES["two-pursuers"]()
print(game.names, "zero-sum:", game.zero_sum)

full = bg.best_response_dynamics(game, 3)
for step in full.steps:
    print(f"round {step.k}  {step.player:>2} responds  orders {step.orders}  improvement {step.improvement:.3e}")

# %%
# Bounded-order dynamics
# ----------------------
# With ``max_order=16`` every new best response is reduced by balanced truncation to order at
# most 16 before the others answer it (DESIGN §7). The values stay exact best-response values
# against the reduced strategies, so the certificates stay exact. The run stops by itself once
# the final profile's NashConv reaches round-off.

result = bg.best_response_dynamics(game, 40, max_order=16)
print(f"{result.status} (stopped by {result.stopped_by}) after {result.rounds} rounds")
nc = result.nash_conv
print("gains from deviating alone:", {name: f"{gain:.2e}" for name, gain in nc.improvements.items()})
print(f"NashConv {nc.total:.3e}, an epsilon-Nash equilibrium with epsilon = {nc.epsilon:.3e}")
print("costs:", {name: round(cost, 6) for name, cost in result.steps[-1].costs.items()})

# %%
# The run at a glance
# -------------------
# :func:`beliefgames.plotting.plot_dynamics` draws every player's cost after each best response,
# what each responder gained (log scale; the star is the final profile's NashConv) and the orders,
# which stop at 16.

from beliefgames.plotting import plot_dynamics  # noqa: E402

plot_dynamics(result)

# %%
# NashConv per round
# ------------------
# The profile after each round (every player has responded once), certified exactly: one best
# response per player against the other two. The evader responds last in each round, so at the
# end of a round its own gain is zero up to round-off; the pursuers' gains fall by about a factor
# 10 per round.

profile = bg.zero_profile(game)
rounds, nash_convs, gains = [], [], {name: [] for name in game.names}
for i, step in enumerate(result.steps, start=1):
    profile = {**profile, step.player: step.strategy}
    if i % len(game.names) == 0:  # the end of a round
        certificate = bg.nash_conv(game, profile)
        rounds.append(step.k)
        nash_convs.append(certificate.total)
        for name in game.names:
            gains[name].append(max(certificate.improvements[name], 1e-17))  # round-off can be < 0
for k, value in zip(rounds, nash_convs):
    print(f"round {k:>2}: NashConv {value:.3e}")

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.5))
ax1.semilogy(rounds, nash_convs, "o-", color="k", label="NashConv (sum)")
for name, values in gains.items():
    ax1.semilogy(rounds, values, ".--", label=f"gain of {name}")
ax1.set_xlabel("round")
ax1.set_ylabel("gain from deviating alone")
ax1.legend(fontsize=8)
orders = {name: [s.orders[name] for s in result.steps] for name in game.names}
for name, values in orders.items():
    ax2.plot(range(1, len(values) + 1), values, ".-", label=name)
ax2.plot(range(1, len(full.steps) + 1), [max(s.orders.values()) for s in full.steps], "x:", color="0.4",
         label="largest order, full-order run")
ax2.set_xlabel("step (one best response)")
ax2.set_ylabel("strategy order")
ax2.set_yscale("log")
ax2.legend(fontsize=8)
fig.suptitle("two-pursuers: bounded-order (max_order=16) best-response dynamics")
fig.tight_layout()
plt.show()
