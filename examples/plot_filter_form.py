"""
Acting on the newest measurement (filter form)
==============================================

In the paper's strategy class a player's input at time t uses its measurements up to t − 1
(``information="predictor"``). A player that controls a real system acts on the newest reading
too: ``information="filter"`` gives the LQG controller with the current estimate, a strategy with
a feedthrough ``u = H ξ + J y`` (DESIGN §8). This tutorial brackets the value of the paper's
example under the four information patterns and shows what the newest measurement is worth to
each player.

Run it on its own with ``python examples/plot_filter_form.py`` (about a second).
"""

# %%
# One best response in each form
# ------------------------------
# Against the zero strategy of the maximiser, the minimiser's predictor-form and filter-form best
# responses; the filter form has a feedthrough ``J``.

import matplotlib.pyplot as plt

import beliefgames as bg

game = bg.examples.paper_game()
zero = bg.LinearStrategy.zero("max", game)
predictor = bg.best_response(game, "min", zero)
filter_form = bg.best_response(game, "min", zero, information="filter")
print(f"predictor form: value {predictor.model.cost:.10f}, order {predictor.order}, J = {predictor.J}")
print(f"filter form:    value {filter_form.model.cost:.10f}, order {filter_form.order}, J = {filter_form.J}")

# %%
# The value under each information pattern
# ----------------------------------------
# ``information`` is one pattern for every player or a pattern per player. Each run iterates
# until its gap is at most 1e-9 of the value, so each bracket is certified.

patterns = {
    "both predictor": "predictor",
    "both filter": "filter",
    "minimiser filter": {"min": "filter"},
    "maximiser filter": {"max": "filter"},
}
runs = {label: bg.best_response_dynamics(game, iterations=None, rtol=1e-9, information=pattern)
        for label, pattern in patterns.items()}
for label, run in runs.items():
    low, high = run.value_bracket
    print(f"{label:>17}: value in [{low:.10f}, {high:.10f}] after {len(run.iterations)} iterations")


def value(label):
    low, high = runs[label].value_bracket
    return 0.5 * (low + high)


print(f"the minimiser's newest measurement is worth {value('both predictor') - value('minimiser filter'):.4f} "
      f"against a predictor-form maximiser, {value('maximiser filter') - value('both filter'):.4f} against a "
      "filter-form one")
print(f"the maximiser's newest measurement is worth {value('maximiser filter') - value('both predictor'):.4f} "
      f"against a predictor-form minimiser, {value('both filter') - value('minimiser filter'):.4f} against a "
      "filter-form one")

# %%
# Convergence
# -----------
# With both players in filter form the dynamics also converge much faster.

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.5))
for label, run in runs.items():
    ks = [it.k for it in run.iterations]
    ax1.semilogy(ks, [it.gap for it in run.iterations], "o-", ms=3, label=label)
ax1.set_xlabel("iteration k")
ax1.set_ylabel("gap (exploitability)")
ax1.legend(fontsize=8)
labels = list(runs)
ax2.barh(labels, [value(label) for label in labels], color=["C0", "C1", "C2", "C3"])
ax2.set_xlim(2.9, 3.5)
ax2.set_xlabel("value of the game")
fig.suptitle("paper example: predictor and filter form")
fig.tight_layout()
plt.show()
