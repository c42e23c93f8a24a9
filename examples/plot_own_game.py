"""
Your own game: from a TOML file to a certified value
====================================================

A researcher's own two-player zero-sum game with three states, written as a game file,
loaded with :func:`beliefgames.load_game`, made bounded with
:func:`beliefgames.boundedness_threshold`, solved by best-response dynamics until the value
bracket is certified to 1e-9 of the value, saved as ``result.json`` and loaded back.

Every file goes to a temporary directory; run it on its own with
``python examples/plot_own_game.py``.
"""

# %%
# The game file
# -------------
# A pursuer (player ``"min"``) chases an evader (``"max"``) along a line. The state is
# ``x = (relative position, pursuer velocity, evader velocity)``; each player pushes its own
# velocity. The pursuer measures only the relative position; the evader measures the relative
# position and, more precisely, its own velocity. ``Q`` weighs the squared distance; the evader's
# input weight ``R2`` must be negative definite (the maximiser's effort is a cost to it). The keys
# are the matrix names of DESIGN §1; a flat ``B1`` is a column, a flat ``C1`` a row, a scalar a
# 1×1 matrix.

import shutil
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import beliefgames as bg

GAME_TOML = """\
# relative position, pursuer velocity, evader velocity
[game]
A  = [[1.0, 0.1, -0.1], [0.0, 0.9, 0.0], [0.0, 0.0, 0.8]]
B1 = [0.0, 0.1, 0.0]
B2 = [0.0, 0.0, 0.1]
C1 = [1.0, 0.0, 0.0]
C2 = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
W  = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]
V1 = 0.5
V2 = [[1.0, 0.0], [0.0, 0.1]]
Q  = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
R1 = 0.1
R2 = -0.1
"""

workdir = Path(tempfile.mkdtemp(prefix="beliefgames-own-game-"))
game_file = workdir / "my_game.toml"
game_file.write_text(GAME_TOML, encoding="utf-8")

game = bg.load_game(game_file)
print(game)

# %%
# How negative must R2 be?
# ------------------------
# With ``R2 = -0.1`` the evader's effort is so cheap that its best response is unbounded (it
# would gain more from a large input than the input costs): the dynamics fail in the first
# iteration, with an error that names the player and the condition (``throw=False`` returns the
# failure instead of raising it).

print(bg.best_response_dynamics(game, 10, throw=False).failure)

# %%
# :func:`beliefgames.boundedness_threshold` finds the least scale ``s`` for which ``R2 -> s R2`` keeps the first K best-response iterations
# bounded, both ends of the bracket checked by running the dynamics. The threshold tightens with
# the iteration, so we take it for K = 10 and add a margin.

threshold = bg.boundedness_threshold(game, 10)
print(f"R2 must be scaled by more than {threshold.unbounded_scale:.4f}; "
      f"{threshold.scale:.4f} keeps 10 iterations bounded")
game = game.replace(R2=1.5 * threshold.R2)
print("R2 =", game.R2)

# %%
# Best-response dynamics until converged
# --------------------------------------
# ``iterations=None`` iterates until the certificate (here the gap, the exploitability of the
# pair of strategies) is at most ``rtol`` times the largest cost; the value of the game lies in
# the bracket ``[max cost_min, min cost_max]``.

result = bg.best_response_dynamics(game, iterations=None, rtol=1e-9)
print(f"status: {result.status} (stopped by {result.stopped_by}) after {len(result.iterations)} iterations")
print(f"{'k':>3} {'order_min':>9} {'order_max':>9} {'cost_min':>14} {'cost_max':>14} {'gap':>10}")
for it in result.iterations:
    print(f"{it.k:>3} {it.order_min:>9} {it.order_max:>9} {it.cost_min:>14.10f} {it.cost_max:>14.10f} {it.gap:>10.3e}")
low, high = result.value_bracket
print(f"the value of the game lies in [{low:.10f}, {high:.10f}]")

# %%
# Save the result and load it back
# --------------------------------
# ``result.save(path)`` writes what ``beliefgames run --out DIR`` writes (``DIR/result.json``): the
# game, every iteration and step, the certificates and the final strategies, with the file's
# provenance (``beliefgames show DIR/result.json`` summarises it).
# :func:`beliefgames.load_result` reads back the game and the final profile; evaluating that
# profile gives the costs that were saved with its last step.

result.save(workdir / "result.json")
saved = bg.load_result(workdir / "result.json")
print("saved profile:", {name: s.order for name, s in saved.profile.items()}, "(orders)")

evaluation = bg.evaluate(saved.game, saved.profile)
saved_costs = saved.data["steps"][-1]["costs"]
print("costs saved in result.json:    ", saved_costs)
print("costs of the loaded profile:   ", evaluation.costs)
assert all(np.isclose(evaluation.costs[name], saved_costs[name], rtol=1e-9, atol=0) for name in saved_costs)
assert np.isclose(evaluation.cost, result.iterations[-1].cost_max, rtol=1e-9)

# %%
# The costs against the iteration
# -------------------------------
# :func:`beliefgames.plotting.plot_dynamics` draws any run (or a saved one, ``saved`` here): the
# minimiser's best-response value ``cost_min`` rises and the maximiser's ``cost_max`` falls towards
# the value; their gap (log scale) certifies how close each pair is to a Nash equilibrium.  The
# orders stop growing after a few iterations: by default every best response is replaced by its
# realization minimal to round-off before the other answers it (DESIGN §10), and the costs above
# are exact for the strategies played.

from beliefgames.plotting import plot_dynamics, plot_spectra  # noqa: E402

plot_dynamics(saved)

# %%
# Why the dynamics converge: the belief models' spectra
# -----------------------------------------------------
# :func:`beliefgames.analysis.analyse_dynamics` computes the Gramians and Hankel singular values of
# every best response's belief model (from a run, or from the models saved in ``result.json``):
# they decay exponentially, so the growing belief states add less and less (paper Section IV).
# That is why the default may keep the belief states to round-off; to see it, the analysis counts
# the eigenvalues of the *full* belief models, so it needs the paper's full-order algorithm,
# ``compression="none"`` (``beliefgames run --analyse`` runs it).

from beliefgames.analysis import analyse_dynamics  # noqa: E402

full = bg.best_response_dynamics(game, iterations=8, compression="none")
plot_spectra(analyse_dynamics(full))

shutil.rmtree(workdir)  # the temporary files
plt.show()
