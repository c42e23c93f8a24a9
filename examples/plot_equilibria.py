"""
A game with several equilibria
==============================

Best-response dynamics find at most one equilibrium per start and order of play, and never one
that repels them. Two players share one unstable scalar plant ``x+ = 5 x + u1 + u2 + w`` and each
pays ``x^2 + u_i^2`` (example ``scalar-game``): either could stabilise it alone, so there are three
equilibria: one player does nearly all the work (two of them), or both share it equally (the
middle one). This tutorial finds all three, with full state information and with noisy
measurements, certifies each by its exact NashConv, and shows why the dynamics never reach the
middle one (DESIGN §11).

Run it on its own with ``python examples/plot_equilibria.py`` (a few seconds).
"""

# %%
# Perfect information: the coupled Riccati equations
# ---------------------------------------------------
# :func:`beliefgames.perfect_information.feedback_nash_equilibria` solves the equilibrium
# conditions ``K_i = BR_i(K_-i)`` by Newton's method from several starts; each solution is checked
# against each player's own Riccati equation.

import matplotlib.pyplot as plt

import beliefgames as bg
from beliefgames.perfect_information import feedback_nash_equilibria

game = bg.examples.scalar_game(a=5.0, V=0.01)
full = feedback_nash_equilibria(game)
for e in full:
    gains = ", ".join(f"{name} {K[0, 0]:+.6f}" for name, K in e.gains.items())
    print(f"gains {gains}; costs {e.costs['p1']:.6f} / {e.costs['p2']:.6f}; residual {e.residual:.1e}; "
          f"closed loop {e.spectral_radius:.3f}  ({e.start})")

# %%
# Noisy measurements: every equilibrium the starts find
# -----------------------------------------------------
# :func:`beliefgames.equilibria` starts from the dynamics in each order of play and from the
# perfect-information equilibria made certainty-equivalent, refines each start by a Newton-type
# solve on the strategies' frequency responses, and lists a profile only when its exact NashConv
# is at most 1e-10 of the largest cost. The two outer equilibria are what the dynamics reach
# (attracting); the middle one is found only by Newton's method.

found = bg.equilibria(game, starts=0, information="filter")
for k, e in enumerate(found, 1):
    orders = "/".join(str(o) for o in e.orders.values())
    print(f"#{k}: costs {e.costs['p1']:.8f} / {e.costs['p2']:.8f}, NashConv {e.nash_conv.total:.1e}, "
          f"orders {orders}; found by {e.start} ({e.method}); attracting: {e.attracting}")

# %%
# Why the dynamics miss the middle one
# ------------------------------------
# Left: every player's cost at each equilibrium. Right: with full information, one round of
# best responses maps player 1's gain ``k`` to ``BR_1(BR_2(k))``; the equilibria are the fixed
# points on the diagonal. Where the map is steeper than the diagonal (the middle one) a round moves
# away from the equilibrium: it repels best-response iteration, but Newton's method converges to it.

from beliefgames.equilibrium_search import figure_equilibria  # noqa: E402

figure_equilibria(found, game, perfect=full)
plt.show()
