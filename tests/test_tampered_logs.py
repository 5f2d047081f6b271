"""A log folder whose arrays or header were altered is bad input (one line naming the file
and the entry, exit 2), never an exit 1 with numpy's message, nor a video of NaN."""

import json

import numpy as np
import pytest

from mjtrack.cli import main
from mjtrack.sim.log import EpisodeLog


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    folder = tmp_path_factory.mktemp("log") / "good"
    assert main(["run", "paper-exp1", "--steps", "3", "--quiet", "--out", str(folder)]) == 0
    return folder


def _strings(array):
    return array.astype(str)


def _first(value):
    def change(array):
        array = array.copy()
        array.reshape(-1)[0] = value
        return array
    return change


ARRAYS = [
    ("motion_time", _strings), ("gamma", _strings), ("delta", _strings),
    ("states", _first(np.nan)), ("targets", _first(np.nan)), ("robots", _first(np.inf)),
    ("motion", _first(np.nan)), ("motion_time", _first(np.nan)),
    ("estimate", _first(np.nan)), ("covariance", _first(np.inf)),
    ("gamma", _first(7)), ("status", lambda a: np.zeros(a.shape)),
    ("failures", lambda a: np.array([[0, 99, 0, 0]])),
    ("failures", lambda a: np.array([[-1, 0, 0, 0]])),
    ("failures", lambda a: np.array([[0.5, 0, 0, 0]])),
    ("states", lambda a: a[:, :-1]), ("motion", lambda a: a[:, :-1]),
    ("states", lambda a: a[:, 0]), ("motion", lambda a: a[:, 0]),
    ("motion_time", lambda a: a[:, None]), ("motion", lambda a: a[:-1]),
]
HEADER = [("control_period", 0.0), ("control_period", -0.1), ("control_period", None),
          ("timestep", 0), ("seed", "x")]


def _copy(good, folder):
    folder.mkdir()
    for item in good.iterdir():
        (folder / item.name).write_bytes(item.read_bytes())
    return folder


@pytest.mark.parametrize("name, change", ARRAYS)
def test_a_tampered_array_is_one_line_naming_it(good, tmp_path, capsys, name, change):
    folder = _copy(good, tmp_path / "tampered")
    with np.load(folder / "episode.npz") as stored:
        arrays = {key: stored[key] for key in stored.files}
    arrays[name] = change(arrays[name])
    np.savez(folder / "episode.npz", **arrays)
    capsys.readouterr()
    assert main(["render", str(folder), "--quiet", "--size", "32x32", "--fps", "2"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mjtrack: error: ") and f"{folder / 'episode.npz'}: {name} " in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "tampered.mp4").exists()
    assert "Error" not in err  # the log's own message, not one from numpy or the replay


def test_whole_numbers_stored_as_floats_are_named_for_what_they_must_be(good, tmp_path,
                                                                         capsys):
    folder = _copy(good, tmp_path / "tampered")
    with np.load(folder / "episode.npz") as stored:
        arrays = {key: stored[key] for key in stored.files}
    arrays["gamma"] = arrays["gamma"].astype(float)
    np.savez(folder / "episode.npz", **arrays)
    assert main(["render", str(folder), "--quiet", "--size", "32x32", "--fps", "2"]) == 2
    assert "gamma holds float64 values, not integers" in capsys.readouterr().err


@pytest.mark.parametrize("key, value", HEADER)
def test_a_tampered_header_is_one_line_naming_the_entry(good, tmp_path, capsys, key, value):
    folder = _copy(good, tmp_path / "tampered")
    meta = json.loads((folder / "meta.json").read_text())
    meta[key] = value
    (folder / "meta.json").write_text(json.dumps(meta))
    capsys.readouterr()
    assert main(["render", str(folder), "--quiet", "--size", "32x32", "--fps", "2"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mjtrack: error: ") and f"{folder / 'meta.json'}: " in err
    assert key in err and len(err.strip().splitlines()) == 1


def test_the_untampered_log_loads(good):
    assert EpisodeLog.load(good).steps == 3
