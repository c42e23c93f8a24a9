"""Hostile conditions: planted symlinks, concurrent writers, signals, killed parents, bad outputs.

Each test rebuilds a case a hostile tester found; the comment names what went wrong before."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from beliefgames import cli
from beliefgames.io import write_json

# --- writes ------------------------------------------------------------------------------------


def test_a_planted_symlink_is_never_followed(tmp_path):
    """Before: every output went through DIR/NAME.tmp, so a symlink planted there made beliefgames
    overwrite its target.  Now the temporary name is unique and created exclusively; a symlink at
    the final name is replaced itself, its target untouched."""
    precious = tmp_path / "precious.txt"
    precious.write_text("keep me")
    out = tmp_path / "out"
    out.mkdir()
    (out / "result.json.tmp").symlink_to(precious)
    (out / ".result.json.tmp").symlink_to(precious)
    write_json(out / "result.json", {"a": 1})
    assert precious.read_text() == "keep me"
    assert json.loads((out / "result.json").read_text()) == {"a": 1}
    (out / "linked.json").symlink_to(precious)
    write_json(out / "linked.json", {"b": 2})
    assert precious.read_text() == "keep me" and not (out / "linked.json").is_symlink()
    assert json.loads((out / "linked.json").read_text()) == {"b": 2}


def test_concurrent_writers_of_one_file(tmp_path):
    """Before: two writers shared the temporary name and one failed with FileNotFoundError."""
    path, errors = tmp_path / "result.json", []

    def writer(k):
        try:
            for j in range(25):
                write_json(path, {"writer": k, "j": j, "pad": list(range(200))})
        except Exception as exc:  # noqa: BLE001 - the test reports any failure
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    data = json.loads(path.read_text())  # whole: one writer's complete file
    assert data["j"] == 24 and data["pad"] == list(range(200))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]  # no temporary file left


def test_a_refused_value_leaves_no_file(tmp_path):
    with pytest.raises(ValueError):
        write_json(tmp_path / "x.json", {"cost": float("nan")})
    assert list(tmp_path.iterdir()) == []


def test_out_is_checked_before_any_computation(tmp_path, capsys):
    """Before: --out pointing at a file was found only after the computation."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    start = time.perf_counter()
    code = cli.main(["run", "--example", "paper", "-k", "40", "--out", str(blocker)])
    assert code == 2 and time.perf_counter() - start < 1.0
    assert "is not a directory" in capsys.readouterr().err
    assert blocker.read_text() == ""


# --- signals -----------------------------------------------------------------------------------

def _start(*args, cwd):
    return subprocess.Popen([sys.executable, "-u", "-m", "beliefgames.cli", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for_rows(proc, rows, timeout=60):
    """Read the run's table until ``rows`` iteration rows have been printed."""
    seen, deadline = 0, time.monotonic() + timeout
    while seen < rows:
        line = proc.stdout.readline()
        assert line and time.monotonic() < deadline, "the run ended or stalled before the signal"
        words = line.split()
        if words and words[0].isdigit():  # an iteration row: "k cost_min cost_max gap ..."
            seen += 1
    return seen


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_signal_keeps_the_finished_iterations(tmp_path, signum):
    """Before: SIGTERM or SIGHUP during `run` wrote nothing after 9 finished iterations.  Now every
    stop signal ends the run like Ctrl-C: result.json holds the finished iterations, exit 128 + signal."""
    proc = _start("run", "--example", "paper", "-k", "400", "--out", tmp_path / "out", cwd=tmp_path)
    _wait_for_rows(proc, 6)
    os.kill(proc.pid, signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signum, err
    data = json.loads((tmp_path / "out" / "result.json").read_text())
    assert data["status"] == "interrupted" and 6 <= len(data["iterations"]) < 400
    assert signal.Signals(signum).name in err and "Traceback" not in err


def test_an_interrupted_analysis_keeps_the_iterations(tmp_path, monkeypatch, capsys):
    """Before: Ctrl-C during `run --analyse` exited 130 and wrote nothing although every iteration
    had finished."""
    def interrupted(result):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "analyse_dynamics", interrupted)
    code = cli.main(["run", "--example", "paper", "-k", "3", "--analyse", "--out", str(tmp_path), "-q"])
    assert code == 130
    data = json.loads((tmp_path / "result.json").read_text())
    assert len(data["iterations"]) == 3 and data["status"] == "completed"
    assert data["analysis"] is None and "interrupted" in data["analysis_skipped"]
    assert "SIGINT" in capsys.readouterr().err


def _children(pid):
    psutil = pytest.importorskip("psutil")  # installed with dask[distributed], a test dependency
    return psutil.Process(pid).children(recursive=True)


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM])
def test_sweep_workers_die_with_their_parent(tmp_path, signum):
    """Before: killing a sweep (SIGKILL or SIGTERM) left its worker processes running forever."""
    import psutil

    proc = _start("sweep", "--instances", 400, "--iterations", 10, "--chunk-size", 5, "--workers", 2,
                  "--no-progress", "--out", tmp_path / "sweep", cwd=tmp_path)
    deadline = time.monotonic() + 60
    while len(_children(proc.pid)) < 2:
        assert proc.poll() is None and time.monotonic() < deadline, "the sweep ended before it was killed"
        time.sleep(0.2)
    time.sleep(1.0)
    workers = _children(proc.pid)
    os.kill(proc.pid, signum)
    proc.communicate(timeout=60)
    if signum == signal.SIGTERM:
        assert proc.returncode == 128 + signum
    gone, alive = psutil.wait_procs(workers, timeout=10)
    for p in alive:  # do not leave them behind even when the check fails
        p.kill()
    assert alive == [], f"workers still running: {[p.pid for p in alive]}"


def test_stop_signal_handlers_are_restored():
    before = signal.getsignal(signal.SIGTERM)
    assert cli.main(["example", "paper"]) == 0
    assert signal.getsignal(signal.SIGTERM) is before


def test_stopped_is_a_keyboard_interrupt_naming_the_signal():
    exc = cli.Stopped(signal.SIGHUP)
    assert isinstance(exc, KeyboardInterrupt) and str(exc) == "SIGHUP" and cli._exit_code(exc) == 129
    assert cli._exit_code(KeyboardInterrupt()) == 130
