"""What the figures and the table of `run` show of a researcher's own game (issue 31, round 3): the
analysis figures say which rounds they leave out and why and draw the player with the most stable
rounds, study figures are titled with the game file's name (not its path), and the `run` table is
aligned in columns for any names, orders and numbers."""

import re
from types import SimpleNamespace

import numpy as np
import pytest

import beliefgames as bg
from beliefgames import cli
from beliefgames.analysis import (AnalysedRounds, analyse_dynamics, analyse_system, analysed_rounds,
                                  most_analysed_player)
from beliefgames.plotting import plot_cholesky, plot_spectra, pyplot


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    pyplot().close("all")


def _schur_stable_rounds(result, player):
    """The rounds in which ``player``'s belief model is Schur stable, from the eigenvalues of the
    models the run kept (not from the analysis)."""
    return [s.k for s in result.steps if s.player == player
            and np.abs(np.linalg.eigvals(s.best_response.model.A)).max() < 1.0]


def _notes(ax):
    """The notes of a panel, each with its wrapped lines joined."""
    return [" ".join(t.get_text().split("\n")) for t in ax.texts]


# --- item 1: the analysis figures say what they leave out and draw the best-covered player ------------

@pytest.fixture(scope="module")
def later_unstable():
    """The scalar game (a = 2) whose second player's belief model is Schur stable in round 1 only and
    the first player's in no round (8 rounds at full order: orders up to 16)."""
    game = bg.examples.scalar_game(a=2.0, V=0.01, q=(1.0, 5.0), r=(1.0, 0.1))
    result = bg.best_response_dynamics(game, 8, compression="none")
    return result, analyse_dynamics(result)


@pytest.fixture(scope="module")
def one_against_ten():
    """The scalar game (a = 1.1) where p1's belief model is Schur stable in round 10 only and p2's in
    all ten rounds."""
    game = bg.examples.scalar_game(a=1.1, V=0.01, q=(1.0, 5.0), r=(0.1, 1.0))
    result = bg.best_response_dynamics(game, 10, compression="none")
    return result, analyse_dynamics(result)


def test_spectra_name_the_rounds_whose_belief_model_is_unstable(later_unstable):
    """Bug caught: spectra.png drew round 1 only for a player whose later belief models are not Schur
    stable, with no mark, as if the later rounds had not been run.  Now each of its panels says
    "rounds 2-8: model not Schur stable, no Gramians", in a strip above the data."""
    result, analysis = later_unstable
    assert _schur_stable_rounds(result, "p2") == [1] and _schur_stable_rounds(result, "p1") == []
    found = analysed_rounds(analysis, "p2")
    assert (found.stable, found.unstable, found.absent, found.rounds) == ((1,), tuple(range(2, 9)), (), 8)
    fig = plot_spectra(analysis)
    p1_row, p2_row = fig.axes[0:3], fig.axes[3:6]
    for ax in p2_row:
        assert _notes(ax) == ["rounds 2-8: model not Schur stable, no Gramians"]
        curves = [line for line in ax.lines if len(line.get_xdata()) > 0 and line.get_linestyle() == "-"]
        assert len(curves) == 1  # round 1 only
        top = max(np.max(line.get_ydata()) for line in curves)
        assert ax.get_ylim()[1] > 10 * top  # the note has a strip of its own: it hides no curve
    for ax in p1_row:  # no stable round at all: the empty panel says so, and which rounds
        (note,) = _notes(ax)
        assert note.startswith("no Schur-stable belief model") and "rounds 1-8: model not Schur stable" in note


def test_a_round_without_a_best_response_is_named():
    """Bug caught: a run that failed within round 3 (the paper's game with R2 = -5: the maximiser's
    third best response is unbounded) drew the maximiser's rounds 1-2 as if it had had only two.  Now
    its panels say that round 3 has no best response."""
    result = bg.best_response_dynamics(bg.examples.paper_game(R2=-5.0), 6, throw=False, compression="none")
    assert result.status == "failed" and [(s.k, s.player) for s in result.steps][-1] == (3, "min")
    analysis = analyse_dynamics(result)
    assert analysed_rounds(analysis, "max").absent == (3,) and analysed_rounds(analysis, "min").absent == ()
    fig = plot_spectra(analysis)
    assert all(not _notes(ax) for ax in fig.axes[0:3])  # the minimiser has all three rounds
    for ax in fig.axes[3:6]:
        assert _notes(ax) == ["round 3: no best response (the run had ended)"]


def test_missing_rounds_are_joined_into_ranges():
    """Bug caught (in the making): a note that lists every round ("rounds 1, 3, 4, 5") or calls one
    round "rounds"."""
    found = AnalysedRounds("p", 9, stable=(2, 6), cholesky=(2,), unstable=(1, 3, 4, 5), absent=(9,))
    assert found.missing() == ("rounds 1, 3-5: model not Schur stable, no Gramians",
                               "round 9: no best response (the run had ended)")
    assert found.missing(cholesky=True)[1] == "round 6: no Cholesky estimates (not computed)"


def test_cholesky_draws_the_player_with_the_most_stable_rounds(one_against_ten):
    """Bug caught: cholesky.png showed the first player with any Schur-stable model, p1 with one such
    round, over p2 with ten.  Now the default is the player with the most rounds (of equals the first),
    and a figure of p1 says that rounds 1-9 are missing."""
    result, analysis = one_against_ten
    assert _schur_stable_rounds(result, "p1") == [10] and _schur_stable_rounds(result, "p2") == list(range(1, 11))
    assert most_analysed_player(analysis, cholesky=True) == "p2"
    ax = plot_cholesky(analysis).axes[0]
    assert ax.get_ylabel().startswith("p2:") and not _notes(ax)
    assert len([line for line in ax.lines if len(line.get_xdata()) > 0 and line.get_linestyle() == "-"]) == 10
    ax = plot_cholesky(analysis, "p1", title="own title").axes[0]
    assert ax.get_ylabel().startswith("p1:") and _notes(ax) == ["rounds 1-9: model not Schur stable, no Gramians"]
    assert ax.figure.get_suptitle() == "own title"  # the title does not sit on the note


def test_of_players_with_equally_many_stable_rounds_the_first_is_drawn():
    """Bug caught (in the making): a tie broken by name or by the last player; and a player whose
    models are all unstable picked at all."""
    analysis = analyse_dynamics(bg.best_response_dynamics(bg.examples.paper_game(), 2, compression="none"))
    assert most_analysed_player(analysis) == "min" and most_analysed_player(analysis, cholesky=True) == "min"
    unstable = analyse_system(np.array([[2.0]]), np.array([[1.0]]), np.array([[1.0]]))
    assert unstable.spectra is None and most_analysed_player([{"a": unstable}]) is None


def test_an_analysis_without_estimates_is_not_called_unstable():
    """Bug caught: a run analysed without Cholesky estimates (cholesky=False) gave a Cholesky figure
    that said "no Schur-stable belief model" of models that are stable."""
    analysis = analyse_dynamics(bg.best_response_dynamics(bg.examples.paper_game(), 2, compression="none"),
                                cholesky=False)
    (note,) = _notes(plot_cholesky(analysis).axes[0])
    assert note.startswith("no Cholesky estimates") and "Schur" not in note
    assert "rounds 1-2: no Cholesky estimates (not computed)" in note


def test_run_plot_draws_the_cholesky_figure_of_the_best_covered_player(tmp_path, capsys, monkeypatch):
    """Bug caught: `run --analyse --plot` drew cholesky.png of the first player with a stable round
    (here p1, 1 of 3: the scalar game with a = 1.1) instead of p2 (3 of 3); it now draws p2 and says so.
    (The figures are recorded, not written: what is tested is the choice.)"""
    import beliefgames.plotting as plotting

    drawn, saved = [], []
    real = plotting.plot_cholesky

    def recording(analysis, player=None, **kwargs):
        drawn.append(player)
        return real(analysis, player, **kwargs)

    def not_written(fig, out, name):
        saved.append((name, fig))
        return [tmp_path / f"{name}.png", tmp_path / f"{name}.pdf"]

    monkeypatch.setattr(plotting, "plot_cholesky", recording)
    monkeypatch.setattr(plotting, "save", not_written)
    game = bg.examples.scalar_game(a=1.1, V=0.01)
    path = tmp_path / "own game.toml"
    bg.io.save_game(game, path)
    code = cli.main(["run", str(path), "-k", "3", "--full-order", "--analyse", "--plot", "-q",
                     "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    result = bg.best_response_dynamics(game, 3, compression="none")
    assert _schur_stable_rounds(result, "p1") == [3] and _schur_stable_rounds(result, "p2") == [1, 2, 3]
    assert code == 0 and drawn == ["p2"] and [name for name, _ in saved] == ["dynamics", "spectra", "cholesky"]
    assert "cholesky: player 'p2', the most rounds with a Schur-stable belief model (3 of 3)" in out
    spectra = dict(saved)["spectra"]
    assert _notes(spectra.axes[0]) == ["rounds 1-2: model not Schur stable, no Gramians"]


# --- item 3: the `run` table is aligned in columns --------------------------------------------------

def _table(out):
    """The header and the rows of the table `run` printed (up to the first line that is not a row)."""
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.split()[:1] == ["k"])
    rows = []
    for line in lines[start + 1:]:
        if not line.split()[0].isdigit():
            break
        rows.append(line)
    return lines[start], rows


def _assert_aligned(header, rows, left=()):
    """Every row has one cell per header word; a cell ends where its header word ends (right-aligned),
    or for the columns ``left`` starts where it starts."""
    spans = [m.span() for m in re.finditer(r"\S+", header)]
    for row in rows:
        cells = [m.span() for m in re.finditer(r"\S+", row)]
        assert len(cells) == len(spans), (header, row)
        for column, (cell, word) in enumerate(zip(cells, spans, strict=True)):
            edge = 0 if column in left else 1
            assert cell[edge] == word[edge], f"column {column} of {row!r} is not under {header!r}"


def _own_names_game():
    """A stable scalar plant with a long player name (its cost header, 19 characters, was wider than the
    column) and a player whose cost is a tiny negative number (-1.3e-06, 15 characters: one more than
    the column had)."""
    spec = dict(B=[[1.0]], C=[[1.0]], V=[[0.01]])
    return bg.Game(A=[[0.5]], W=[[1.0]], players={
        "pursuer_left_wing": bg.PlayerSpec(**spec, Q=[[1.0]], R={"pursuer_left_wing": [[1.0]]}),
        "e": bg.PlayerSpec(**spec, Q=[[-1e-6]], R={"e": [[1.0]]})})


def test_the_step_table_is_aligned_for_long_names_and_negative_costs(tmp_path, capsys):
    """Bug caught: the N-player table had fixed widths (player 8, orders 16, costs 14), so a long
    player name or a cost such as -1.33e-06 pushed the rest of its row (or the header) out of line.
    Now every column is as wide as its widest possible value, numbers right-aligned, names left-aligned,
    each number with its digits of before (9 significant, the gain 3 decimals of the exponent form)."""
    game = _own_names_game()
    path = tmp_path / "own.toml"
    bg.io.save_game(game, path)
    assert cli.main(["run", str(path), "-k", "12", "--all-iterations"]) == 0
    header, rows = _table(capsys.readouterr().out)
    assert header.split() == ["k", "player", "orders", "J_pursuer_left_wing", "J_e", "improvement", "seconds"]
    _assert_aligned(header, rows, left=(1,))
    steps = bg.best_response_dynamics(game, 12, tol=0.0, stop_at_roundoff=False).steps
    assert len(rows) == len(steps) == 24
    for row, step in zip(rows, steps, strict=True):
        k, player, orders, j1, j2, gain, _ = row.split()
        assert (int(k), player) == (step.k, step.player)
        assert orders == "/".join(str(o) for o in step.orders.values())
        assert [j1, j2] == [f"{step.costs[name]:.9g}" for name in game.names]
        assert gain == ("n/a" if step.improvement is None else f"{step.improvement:.3e}")
    assert any(len(row.split()[4]) == 15 and row.split()[4].startswith("-") for row in rows)  # the widest cost


@pytest.mark.parametrize("example, rounds", [("two-pursuers", 3), ("scalar-game", 12)])
def test_the_step_table_of_the_examples_is_aligned(capsys, example, rounds):
    assert cli.main(["run", "--example", example, "-k", str(rounds)]) == 0
    header, rows = _table(capsys.readouterr().out)
    assert len(rows) == rounds * len(bg.examples.EXAMPLES[example]().names)
    _assert_aligned(header, rows, left=(1,))


def test_the_zero_sum_table_is_aligned_with_the_digits_of_before(capsys):
    """The zero-sum table (`run --example paper -k 12`): its header words, every row under them, costs
    with 12 significant digits and the gap with 3 decimals, as before."""
    assert cli.main(["run", "--example", "paper", "-k", "12"]) == 0
    header, rows = _table(capsys.readouterr().out)
    assert header.split() == ["k", "order_min", "order_max", "cost_min", "cost_max", "gap", "seconds"]
    _assert_aligned(header, rows)
    its = bg.best_response_dynamics(bg.examples.paper_game(), 12).iterations
    assert len(rows) == len(its) == 12
    for row, it in zip(rows, its, strict=True):
        assert row.split()[:6] == [str(it.k), str(it.order_min), str(it.order_max), f"{it.cost_min:.12g}",
                                   f"{it.cost_max:.12g}", f"{it.gap:.3e}"]


def test_the_k_column_is_as_wide_as_the_rounds_asked_for():
    """Bug caught: k was 3 wide, so iteration 1000 of `run -k 1000000 --all-iterations` (a run the
    signal tests make) pushed its row out of line; the column is now as wide as the largest round, and an
    order of the order limit (2000) fits its column too."""
    from beliefgames.cli import run as cli_run
    from beliefgames.dynamics import ORDER_LIMIT

    table = cli_run._run_table(bg.examples.paper_game(), 10**6)
    rows = [cli_run._row(table, SimpleNamespace(k=k, order_min=ORDER_LIMIT, order_max=ORDER_LIMIT, cost_min=-1.5e-10,
                                                cost_max=3.25, gap=-2e-16, seconds=1234.5678))
            for k in (1, 999, 1000, 10**6)]
    _assert_aligned(table.header(), rows)
    assert rows[2].split()[:4] == ["1000", "2000", "2000", "-1.5e-10"]


def test_the_orders_column_holds_the_largest_orders_the_run_can_reach():
    """Bug caught (in the making): widths from the full orders of the rounds before a full-order step
    is refused (round 5 of two-pursuers, order 2000+), although a compressed run goes on to any order
    below the limit; and a step's orders wider than the column.  Without -k, three players: every
    order up to the limit fits."""
    from beliefgames.cli import run as cli_run
    from beliefgames.dynamics import ORDER_LIMIT

    table = cli_run._run_table(bg.examples.two_pursuers(), None)
    step = SimpleNamespace(k=100, player="p1", orders=dict.fromkeys(("p1", "p2", "e"), ORDER_LIMIT),
                           costs={"p1": -1e-10, "p2": 1.0, "e": 2.0}, improvement=None, seconds=0.5)
    _assert_aligned(table.header(), [cli_run._step_row(table, step)], left=(1,))
    game = bg.examples.scalar_game()  # two players: the orders of 12 rounds at full order are known
    table = cli_run._run_table(game, 12)
    plan = bg.dynamics.full_order_plan(game, 12)
    largest = {name: max(size for _, who, size in plan.orders if who == name) for name in game.names}
    assert largest == {"p1": 23, "p2": 24}
    step = SimpleNamespace(k=12, player="p2", orders=largest, costs=None, improvement=1e-3, seconds=0.5)
    _assert_aligned(table.header(), [cli_run._step_row(table, step)], left=(1,))


# --- item 2: a study's figure is titled with the game file's name ------------------------------------

@pytest.mark.parametrize("command, extra", [("information", ["-k", "2"]), ("horizon", ["--horizons", "2", "-k", "2"])])
def test_a_study_figure_is_titled_with_the_file_name_not_its_path(tmp_path, capsys, monkeypatch, command, extra):
    """Bug caught: `information /abs/dir/game.toml --out DIR` titled its panel with the file's absolute
    path (the directories of the researcher's machine in a figure meant for a paper).  Now the title is
    the file's name, drawn verbatim ($ escaped for matplotlib's mathtext)."""
    import beliefgames.paper.studies as studies

    drawn = []
    monkeypatch.setattr(studies, "save", lambda fig, out, name: drawn.append(fig) or [])
    folder = tmp_path / "private projects"
    folder.mkdir()
    path = folder / "paper $1.toml"
    bg.io.save_game(bg.examples.paper_game(), path)
    assert cli.main([command, str(path.resolve()), *extra, "--out", str(tmp_path / "out")]) == 0
    capsys.readouterr()
    (fig,) = drawn
    assert fig.axes[0].get_title() == r"paper \$1.toml"  # shown as "paper $1.toml"
    assert all("private projects" not in ax.get_title() for ax in fig.axes)


def test_the_index_labels_of_large_models_do_not_run_into_each_other():
    """Bug caught: the spectra of two-pursuers at full order (orders up to 176) had ten index ticks on
    each narrow panel, whose labels ran together ("100120140160180")."""
    result = bg.best_response_dynamics(bg.examples.two_pursuers(), 3, compression="none")
    fig = plot_spectra(analyse_dynamics(result, cholesky=False))
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes[-4:-1]:  # the bottom row, whose index axis is labelled
        boxes = [t.get_window_extent(renderer) for t in ax.get_xticklabels() if t.get_text()
                 and ax.get_xlim()[0] <= t.get_position()[0] <= ax.get_xlim()[1]]
        assert len(boxes) >= 3
        gaps = [b.x0 - a.x1 for a, b in zip(boxes[:-1], boxes[1:], strict=True)]  # pixels between neighbours
        assert min(gaps) >= 4, [t.get_text() for t in ax.get_xticklabels()]  # a space at least (1 px before)
