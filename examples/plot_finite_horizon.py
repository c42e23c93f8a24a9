"""
Finite horizons
===============

Missions end. ``horizon=T`` turns any game into a T-stage game whose costs are expected totals
``E[sum_{t<T} stage + x_T' Qf x_T]``, with the prior ``x0 ~ N(x0_mean, X0)`` in the cost
(DESIGN §8). Strategies become time-varying, and a best response is a backward Riccati recursion
from the terminal weight with a forward Kalman recursion from the prior. This tutorial brackets the
value of the paper's example for a range of horizons and compares the value per stage with the
stationary value, which it approaches like 1/T.

Run it on its own with ``python examples/plot_finite_horizon.py`` (a few seconds).
"""

# %%
# One finite-horizon game
# -----------------------

import matplotlib.pyplot as plt
import numpy as np

import beliefgames as bg
from beliefgames.paper.studies import horizon_study

game = bg.examples.paper_game()
short = game.replace(horizon=100, Qf=np.eye(2))
result = bg.best_response_dynamics(short, 10)
low, high = result.value_bracket
print(f"T = 100: the expected total lies in [{low:.6f}, {high:.6f}], per stage {low / 100:.6f}")
s = result.last.strategy_min
print(f"the minimiser's strategy: {s.horizon} stages, gains H of shape {s.H.shape}, initial state xi0 of "
      f"shape {s.xi0.shape}")

# %%
# The value per stage against the horizon
# ---------------------------------------
# :func:`beliefgames.paper.studies.horizon_study` certifies the bracket of each T-stage game (here with
# ``Qf = 0`` and ``X0 = I``) and of the stationary game.

horizons = (2, 5, 10, 20, 50, 100)
study = horizon_study(game, "paper", horizons=horizons, iterations=20)
stationary = 0.5 * sum(study.stationary)
for T, (lo, hi), n in zip(study.horizons, study.per_stage, study.iterations):
    print(f"T = {T:>3}: value per stage in [{lo:.7f}, {hi:.7f}] ({n} iterations), "
          f"{stationary - hi:.2e} below the stationary {stationary:.7f}")

per_stage = np.array([0.5 * (lo + hi) for lo, hi in study.per_stage])
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.5))
ax1.semilogx(horizons, per_stage, "o-", label="T-stage game")
ax1.axhline(stationary, color="C3", ls="--", label="stationary value")
ax1.set_xlabel("horizon T")
ax1.set_ylabel("value per stage")
ax1.legend(fontsize=8)
ax2.loglog(horizons, stationary - per_stage, "o-")
ax2.loglog(horizons, (stationary - per_stage[-1]) * horizons[-1] / np.array(horizons), "k:", label="~ 1/T")
ax2.set_xlabel("horizon T")
ax2.set_ylabel("stationary value - value per stage")
ax2.legend(fontsize=8)
fig.suptitle("paper example: finite horizons")
fig.tight_layout()
plt.show()
