"""An unbounded best response says what applies where it happened (issue 31, item 8: `reduce`'s reason for
unbounded low orders named first='max', which does not apply there)."""

from __future__ import annotations

import pytest

import beliefgames as bg
from beliefgames.errors import UnboundedGameError


def test_the_first_mover_hint_only_where_the_others_play_zero():
    """The maximiser of pursuit-evasion (a marginally stable plant, a negative semidefinite own weight) facing
    the zero strategy, as with first='max', is told that moving first needs a stable A; facing a strategy of
    order 1 that also leaves the plant alone (H = 0) it is unbounded for the same reason, but first='max' is
    not named: no one moved first there."""
    game = bg.examples.pursuit_evasion()
    run = bg.best_response_dynamics(game, 2, first="max", throw=False)
    assert isinstance(run.failure, UnboundedGameError) and run.failure.iteration == 1
    assert "answers the others' zero strategies" in str(run.failure) and "first='max'" in str(run.failure)
    idle = bg.LinearStrategy([[0.5]], [[1.0, 0.0]], [[0.0], [0.0]], player="min")
    with pytest.raises(UnboundedGameError, match="open-loop model is unstable") as caught:
        bg.best_response(game, "max", {"min": idle})
    assert "first" not in str(caught.value)
