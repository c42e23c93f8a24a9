"""Long work said or refused at the start (issue 31, item 7 and the long-work cases): a full-order run that
-k dooms is refused before any work with the largest -k that fits; a finite horizon whose bounded-order best
responses cannot fit in memory is refused before the first one runs; a stop during a long finite-horizon
step ends the command at once, with the finished steps and no certificate computed after the stop."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

import beliefgames as bg
from beliefgames.errors import ResourceLimitError


def test_a_full_order_run_that_k_dooms_is_refused_with_the_largest_k_that_fits(tmp_path, capsys):
    """Before: `run -k 5 --full-order` on three players said it would stop in round 5, then ran rounds 1-4
    (minutes, and 89 MB with --analyse).  Now: exit 2 before any step, naming round 5, the order that does not
    fit and -k 4; nothing written.  Without -k (until converged) the run may end earlier: only a note."""
    out = tmp_path / "o"
    assert bg.cli.main(["run", "--example", "two-pursuers", "-k", "5", "--full-order", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "round 5 of -k 5 cannot run" in captured.err and "-k 4 is the most that fits" in captured.err
    assert "order 3192, above the limit of 2000" in captured.err
    assert "k " not in captured.out and not out.exists()


def test_a_horizon_too_long_for_its_bounded_orders_is_refused_before_the_first_best_response(capsys, monkeypatch):
    """Before: `--horizon 3000000 --max-order 2` ran its first best response (order n) for 25 minutes, then
    refused the second (order n + 2).  Now both Python and the command refuse at once, naming the order.  The
    memory limit is lowered so that the same happens at 1000 stages: order 2 fits (1 MB), order 4 (4 MB)
    does not, and the bug's first best response takes a moment instead of minutes."""
    monkeypatch.setattr(bg.lqg, "FINITE_MEMORY_LIMIT", 2 * 2**20)
    game = bg.examples.paper_game().replace(horizon=1000)
    with pytest.raises(ResourceLimitError, match="reaches order 4"):
        bg.best_response_dynamics(game, 2, max_order=2)
    assert bg.cli.main(["run", "--example", "paper", "--horizon", "1000", "--max-order", "2"]) == 2
    captured = capsys.readouterr()
    assert "reaches order 4" in captured.err and "GiB" in captured.err and captured.out == ""


def test_a_stop_during_a_long_finite_horizon_step_ends_the_command_at_once(tmp_path):
    """Before: SIGTERM during a long finite-horizon step printed "interrupted" and went on computing the
    certificate of the last profile (a best response per player over the whole horizon: 65 minutes seen).
    Now the finished steps are written with the certificate marked as not computed, exit 143, and the
    command ends within seconds of the signal (the limit, 30 s, is far above the second it needs and far below
    the certificate's two best responses over 20000 stages)."""
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-u", "-m", "beliefgames.cli", "run", "--example", "paper", "--horizon",
                             "20000", "-k", "3", "--out", str(out)], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        for line in proc.stdout:
            if line.split()[:1] == ["1"]:  # the first iteration's row: the second is under way
                break
        begin = time.monotonic()
        os.kill(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=300)
        stopped_after = time.monotonic() - begin
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 143, err
    assert stopped_after < 30.0, stopped_after
    data = json.loads((out / "result.json").read_text())
    assert data["status"] == "interrupted" and data["nash_conv"] is None
    assert data["nash_conv_reason"] == "not computed: the command was stopped"
    assert "Traceback" not in err
