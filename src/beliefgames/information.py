"""What the information pattern is worth: value brackets under each pattern (DESIGN §8).

In the paper's class a player's input at time t uses its measurements up to t-1 (``"predictor"``);
a player who controls a real system acts on the newest reading too (``"filter"``).  For a two-player
zero-sum game this study runs the best-response dynamics under the four combinations

    pp: both predictor,  ff: both filter,  fp: the minimiser filter,  pf: the maximiser filter,

each to a certified value bracket, and reports what each player gains from its newest measurement:
the minimiser lowers the value from pp to fp (against a predictor-form maximiser) and from pf to ff
(against a filter-form one); the maximiser raises it from pp to pf and from fp to ff.
"""

from __future__ import annotations

from dataclasses import dataclass

from .dynamics import best_response_dynamics
from .errors import InvalidGameError

__all__ = ["PATTERNS", "InformationStudy", "information_study", "figure_information"]

#: label -> (minimiser's pattern, maximiser's pattern)
PATTERNS = {"pp": ("predictor", "predictor"), "ff": ("filter", "filter"),
            "fp": ("filter", "predictor"), "pf": ("predictor", "filter")}


@dataclass(frozen=True, eq=False)
class InformationStudy:
    """Value brackets of one zero-sum game under the four information patterns.

    Attributes
    ----------
    name : str
    brackets : dict
        ``{label: (low, high)}`` (labels of :data:`PATTERNS`), each certified by its own dynamics.
    iterations, status : dict
        Per label the number of iterations run and the run's status.
    """

    name: str
    brackets: dict
    iterations: dict
    status: dict

    def value(self, label):
        """Midpoint of a bracket (the brackets are narrow; see ``brackets`` for the certified bounds)."""
        low, high = self.brackets[label]
        return 0.5 * (low + high)

    @property
    def gains(self):
        """What each player gains from its newest measurement, against each pattern of the other
        (bounds from the brackets: ``(least, most)``)."""
        b = self.brackets

        def lower_by(a, c):  # the value moves from bracket a down to bracket c
            return (b[a][0] - b[c][1], b[a][1] - b[c][0])

        return {"min vs predictor max": lower_by("pp", "fp"), "min vs filter max": lower_by("pf", "ff"),
                "max vs predictor min": lower_by("pf", "pp"), "max vs filter min": lower_by("ff", "fp")}

    def to_dict(self):
        return {"name": self.name, "brackets": {k: list(v) for k, v in self.brackets.items()},
                "gains": {k: list(v) for k, v in self.gains.items()}, "iterations": self.iterations,
                "status": self.status, "patterns": {k: list(v) for k, v in PATTERNS.items()}}


def information_study(game, name="game", *, iterations=40, tol=1e-9):
    """Best-response dynamics of a zero-sum game under the four information patterns.

    Parameters
    ----------
    game : Game
        Two-player zero-sum.
    iterations : int
        Largest number of iterations per pattern.
    tol : float
        Stop a run once its gap (the exact exploitability of the answered pair) is at most ``tol``.

    Raises
    ------
    SolverError
        If a pattern's dynamics fail (e.g. a best response is unbounded), naming the pattern.
    """
    if not game.zero_sum:
        raise InvalidGameError("the information study brackets the value of a two-player zero-sum game")
    first, second = game.names
    brackets, done, status = {}, {}, {}
    for label, (a, b) in PATTERNS.items():
        result = best_response_dynamics(game, iterations, tol=tol, information={first: a, second: b}, throw=False)
        if result.failure is not None:
            raise type(result.failure)(f"pattern {label} ({first} {a}, {second} {b}): {result.failure.condition}",
                                       matrix=result.failure.matrix, player=result.failure.player,
                                       iteration=result.failure.iteration)
        brackets[label], done[label], status[label] = result.value_bracket, len(result.iterations), result.status
    return InformationStudy(name, brackets, done, status)


def figure_information(studies, out):
    """Each game's four certified brackets (relative to the both-predictor value) on one axis."""
    from .plotting import pyplot, save

    plt = pyplot()
    fig, axes = plt.subplots(1, len(studies), figsize=(5.2 * len(studies), 3.6), squeeze=False)
    words = {"pp": "both predictor", "ff": "both filter", "fp": "minimiser filter", "pf": "maximiser filter"}
    for ax, study in zip(axes[0], studies):
        base = study.value("pp")
        ticks = []
        for row, (label, (low, high)) in enumerate(study.brackets.items()):
            ax.plot([low - base, high - base], [row, row], lw=6, solid_capstyle="butt", color=f"C{row}")
            ax.plot([study.value(label) - base], [row], "|", color=f"C{row}", ms=14, mew=2)
            ticks.append(f"{words[label]}\n{study.value(label):.6f} (bracket width {high - low:.0e})")
        ax.set_yticks(range(len(study.brackets)), ticks, fontsize=8)
        ax.axvline(0.0, color="0.5", lw=0.8)
        ax.set_xlabel("value minus the both-predictor value")
        ax.set_title(study.name, fontsize=9)
        ax.invert_yaxis()
        ax.margins(x=0.1, y=0.15)
    fig.tight_layout()
    return save(fig, out, "information")
