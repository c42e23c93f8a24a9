"""Game files: exact round trips in four formats, and clear errors for bad files."""

import json

import numpy as np
import pytest
import scipy.io

import beliefgames as bg
from beliefgames.io import game_to_dict


def _same(a, b):
    """Same kind, same players in the same order, bit-identical arrays."""
    return type(a) is type(b) and a.names == b.names and game_to_dict(a) == game_to_dict(b)


@pytest.mark.parametrize("name", list(bg.examples.EXAMPLES))
def test_toml_round_trip_is_exact(tmp_path, name):
    g = bg.examples.EXAMPLES[name]()
    path = tmp_path / "g.toml"
    path.write_text(bg.game_to_toml(g, comment="a comment\nover two lines"))
    assert _same(bg.load_game(path), g)


def test_json_npz_mat_round_trips(tmp_path, spoofing):
    data = game_to_dict(spoofing)
    (tmp_path / "g.json").write_text(json.dumps(data))
    (tmp_path / "r.json").write_text(json.dumps({"game": data, "iterations": []}))
    np.savez(tmp_path / "g.npz", **{k: np.asarray(v) for k, v in data.items()})
    scipy.io.savemat(tmp_path / "g.mat", {k: np.asarray(v) for k, v in data.items()})
    for name in ("g.json", "r.json", "g.npz", "g.mat"):
        assert _same(bg.load_game(tmp_path / name), spoofing), name


def test_scalars_and_flat_vectors(tmp_path, paper):
    path = tmp_path / "short.toml"
    path.write_text("""[game]
A = [[-0.3063, -0.3580], [0.5575, -0.5273]]
B1 = [1, 1]
B2 = [1, 1]
C1 = [1, 1]
C2 = [1, 1]
W = [[1, 0], [0, 1]]
V1 = 1
V2 = 1.0
Q = [[1, 0], [0, 1]]
R1 = 1
R2 = -7.5
""")
    assert _same(bg.load_game(path), paper)


@pytest.mark.parametrize(
    "text, words",
    [
        ("[game]\nA = 1\n", ["missing key", "'B1'"]),
        ("[game]\nA = 1\nB1 = 1\nB2 = 1\nC1 = 1\nC2 = 1\nW = 1\nV1 = 1\nV2 = 1\nQ = 1\nR1 = 1\nR2 = -1\nR3 = 1\n",
         ["unknown key", "'R3'"]),
        ("[game]\nA = 1\nB1 = 1\nB2 = 1\nC1 = 1\nC2 = 1\nW = nan\nV1 = 1\nV2 = 1\nQ = 1\nR1 = 1\nR2 = -1\n",
         ["W", "non-finite"]),
        ("[game]\nA = 1\nB1 = 1\nB2 = 1\nC1 = 1\nC2 = 1\nW = 1\nV1 = 1\nV2 = 1\nQ = [1, 2]\nR1 = 1\nR2 = -1\n",
         ["Q (the state weight)", "flat list of 2", "1 x 1"]),
        ("[game]\nA = 1\nB1 = 1\nB2 = 1\nC1 = 1\nC2 = 1\nW = 1\nV1 = 1\nV2 = 1\nQ = 1\nR1 = 1\nR2 = 'x'\n",
         ["R2 (the maximiser's input weight)", "real numbers", "string"]),
        ("[game]\nA = [[1, 2], [3]]\nB1 = 1\nB2 = 1\nC1 = 1\nC2 = 1\nW = 1\nV1 = 1\nV2 = 1\nQ = 1\nR1 = 1\nR2 = -1\n",
         ["A (the state matrix)", "matrix of numbers"]),
    ],
)
def test_bad_content_names_the_key(tmp_path, text, words):
    """A file's values are converted by the game's own constructor, so a message names the key as
    Python does (``Q (the state weight)``), after the file's name."""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(bg.InvalidGameError) as info:
        bg.load_game(path)
    assert str(info.value).startswith(str(path))
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize(
    "name, content, words",
    [
        ("g.toml", "[game\nA = 1", ["cannot read TOML"]),
        ("g.toml", "A = 1\n", ["unknown top-level key", "[game]"]),
        ("g.toml", "", ["no [game] table"]),
        ("g.json", "{not json", ["cannot read JSON"]),
        ("g.json", "[1, 2]", ["object of matrices"]),
        ("g.npz", "garbage", ["cannot read NPZ"]),
        ("g.mat", "garbage", ["cannot read MAT"]),
        ("g.yaml", "A: 1", ["cannot read a game file of format '.yaml'", "use one of .toml"]),
    ],
)
def test_unreadable_files(tmp_path, name, content, words):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(bg.GameFileError) as info:
        bg.load_game(path)
    for word in words:
        assert word in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(bg.GameFileError, match="no such file"):
        bg.load_game(tmp_path / "absent.toml")


def test_npz_never_unpickles(tmp_path, paper):
    data = {k: np.asarray(v) for k, v in game_to_dict(paper).items()}
    data["A"] = np.array([{"evil": 1}], dtype=object)
    np.savez(tmp_path / "p.npz", **data)
    with pytest.raises(bg.GameFileError, match="cannot read NPZ"):
        bg.load_game(tmp_path / "p.npz")


def test_directory_is_not_a_game_file(tmp_path):
    with pytest.raises(bg.GameFileError, match="is a directory"):
        bg.load_game(tmp_path)


@pytest.mark.parametrize("edit, key", [
    (lambda d: d.update(D12=None), "'D12'"),
    (lambda d: d.update(x0_mean=None), "'x0_mean'"),
])
def test_a_json_null_is_refused_naming_the_key(tmp_path, paper, edit, key):
    """A file reaches LQGame / PlayerSpec unconverted, where None means the default: a JSON null is
    refused before, naming its key (a file gives a default by leaving the key out)."""
    data = game_to_dict(paper)
    edit(data)
    (tmp_path / "g.json").write_text(json.dumps(data))
    with pytest.raises(bg.InvalidGameError, match=f"key {key} is null"):
        bg.load_game(tmp_path / "g.json")
    general = game_to_dict(bg.examples.general_sum())
    general["players"]["a"]["Qf"], general["players"]["b"]["R"]["a"] = None, None
    (tmp_path / "h.json").write_text(json.dumps(general))
    with pytest.raises(bg.InvalidGameError, match="key 'players.a.Qf' is null"):
        bg.load_game(tmp_path / "h.json")
    del general["players"]["a"]["Qf"]
    (tmp_path / "h.json").write_text(json.dumps(general))
    with pytest.raises(bg.InvalidGameError, match="key 'players.b.R.a' is null"):
        bg.load_game(tmp_path / "h.json")
