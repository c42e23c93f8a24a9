"""
Reduced-order strategies of the paper's example
===============================================

Best responses grow: on the paper's example the strategies of iteration k have orders
(2k − 1)·2 and 2k·2. The paper concludes that low-order strategies nearly reach equilibrium;
balanced truncation makes that constructive (DESIGN §7). Here the converged pair of the paper's
example is reduced to each order r, and every reduced pair is certified *exactly*: its
exploitability is the gain of each player's full-order best response against it, in the full
game (:func:`beliefgames.reduction.order_study`).

Run it on its own with ``python examples/plot_reduction.py`` (about a second).
"""

# %%
# The full-order pair
# -------------------
# Best-response dynamics until the gap (the exploitability of the pair) is at most 1e-9 of the
# value.

import matplotlib.pyplot as plt

import beliefgames as bg
from beliefgames.reduction import balanced_truncation, order_study

game = bg.examples.paper_game()
result = bg.best_response_dynamics(game, iterations=None, rtol=1e-9)
last = result.last
full = bg.exploitability(game, last.strategy_min, last.strategy_max)
print(f"{result.status} after {len(result.iterations)} iterations: orders {last.order_min} and {last.order_max}")
print(f"exploitability of the full-order pair: {full.total:.3e} (value {full.value:.10f})")

# %%
# One reduction
# -------------
# :func:`~beliefgames.reduction.balanced_truncation` keeps the unstable and marginal modes and
# truncates the stable part by the square-root method; ``error_bound`` is the a-priori bound
# ``||K - K_r||_inf <= 2 * (sum of the discarded Hankel singular values)`` on the transfer
# function from measurements to inputs.

small = balanced_truncation(last.strategy_min, 4)
print(f"order {small.original_order} -> {small.order}, error bound {small.error_bound:.3e}")
print("largest Hankel singular values:", ", ".join(f"{s:.2e}" for s in small.hsv[:8]))

# %%
# Exploitability against the order
# --------------------------------
# Order 1 is exploitable by about 3 % of the value; from order 4 on the reduced pair is as close
# to equilibrium as the full-order pair of order ~100 (at order 5 even a little closer: the
# reduced pair is a different pair, certified on its own).

orders = list(range(1, 17))
rows = order_study(game, (last.strategy_min, last.strategy_max), orders)
print(f"{'r':>3} {'orders':>8} {'bound (min)':>12} {'exploitability':>15}")
for row in rows:
    ex = row.exploitability
    shown = "unbounded" if ex is None else f"{ex.total:.3e}"
    print(f"{row.order:>3} {row.order_min:>4} {row.order_max:>3} {row.error_bound_min:>12.3e} {shown:>15}")

certified = [(row.order, row.exploitability.total) for row in rows if row.exploitability is not None]
fig, ax = plt.subplots(figsize=(6, 3.8))
ax.semilogy([r for r, _ in certified], [e for _, e in certified], "o-", label="reduced pair (exact)")
ax.semilogy(orders, [row.error_bound_min for row in rows], "x:", color="0.5",
            label="a-priori bound, minimiser's strategy")
ax.axhline(full.total, color="C3", ls="--",
           label=f"full-order pair (orders {last.order_min}, {last.order_max})")
ax.set_xlabel("order r of both strategies")
ax.set_ylabel("exploitability")
ax.set_title("paper example: reduced-order strategies")
ax.legend(fontsize=8)
fig.tight_layout()
plt.show()
