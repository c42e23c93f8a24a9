"""beliefgames: best-response dynamics for zero-sum stochastic LQ games with asymmetric
information, with certified value brackets.

>>> import beliefgames as bg
>>> result = bg.best_response_dynamics(bg.examples.paper_game(), iterations=3)
>>> result.iterations[0].order_min, result.iterations[0].order_max
(2, 4)
"""

from importlib.metadata import PackageNotFoundError, version

from . import examples as examples
from .best_response import best_response as best_response
from .dynamics import DynamicsResult as DynamicsResult
from .dynamics import Iteration as Iteration
from .dynamics import best_response_dynamics as best_response_dynamics
from .errors import BeliefGamesError as BeliefGamesError
from .errors import GameFileError as GameFileError
from .errors import InvalidGameError as InvalidGameError
from .errors import LyapunovError as LyapunovError
from .errors import NoStabilisingSolutionError as NoStabilisingSolutionError
from .errors import RiccatiError as RiccatiError
from .errors import SolverError as SolverError
from .errors import UnboundedGameError as UnboundedGameError
from .evaluation import Evaluation as Evaluation
from .evaluation import Exploitability as Exploitability
from .evaluation import evaluate as evaluate
from .evaluation import exploitability as exploitability
from .game import LQGame as LQGame
from .io import game_to_toml as game_to_toml
from .io import load_game as load_game
from .strategy import BeliefModel as BeliefModel
from .strategy import LinearStrategy as LinearStrategy

try:
    __version__ = version("beliefgames")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = [
    "LQGame", "LinearStrategy", "BeliefModel", "best_response", "evaluate", "exploitability",
    "Evaluation", "Exploitability", "best_response_dynamics", "DynamicsResult", "Iteration",
    "load_game", "game_to_toml", "examples", "BeliefGamesError", "InvalidGameError",
    "GameFileError", "SolverError", "RiccatiError", "NoStabilisingSolutionError", "LyapunovError", "UnboundedGameError",
    "__version__",
]
