"""`lerobot-dinov3 generate` behaviour: same seed -> same data whatever --workers, atomic output, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import zarr

from lerobot_dinov3.cli import main


def _arrays(path) -> dict[str, np.ndarray]:
    root = zarr.open_group(str(path), mode="r")
    keys = ["data/img", "data/state", "data/action", "data/keypoint", "data/n_contacts", "meta/episode_ends"]
    return {key: root[key][()] for key in keys}


@pytest.mark.slow
def test_same_seed_same_data_with_one_or_two_workers(tmp_path):
    one, two = tmp_path / "one.zarr", tmp_path / "two.zarr"
    assert main(["generate", "pusht", "--num-demos", "2", "--seed", "3", "--out", str(one), "--no-progress"]) == 0
    assert main(["generate", "pusht", "--num-demos", "2", "--seed", "3", "--workers", "2", "--out", str(two),
                 "--no-progress"]) == 0  # fmt: skip
    a, b = _arrays(one), _arrays(two)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_interrupted_run_leaves_nothing(tmp_path, monkeypatch, capsys):
    from lerobot_dinov3.experts import pusht_writer

    def interrupt(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pusht_writer.PushtWriter, "add", interrupt)
    out = tmp_path / "demos.zarr"
    assert main(["generate", "pusht", "--num-demos", "1", "--out", str(out), "--no-progress"]) == 130
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv, message",
    [
        (["pusht", "--num-demos", "0", "--out", "x.zarr"], "--num-demos must be >= 1"),
        (["pusht", "--num-demos", "1", "--out", "x.hdf5"], "expected a .zarr directory"),
        (["robomimic", "--task", "lift", "--num-demos", "1", "--out", "x.zarr"], "expected a .hdf5 file"),
        (["pusht", "--num-demos", "1", "--workers", "0", "--out", "x.zarr"], "--workers must be >= 1"),
    ],
)
def test_bad_input_is_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["generate", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_existing_output_needs_overwrite(tmp_path, capsys):
    out = tmp_path / "demos.zarr"
    out.mkdir()
    assert main(["generate", "pusht", "--num-demos", "1", "--out", str(out), "--no-progress"]) == 2
    assert "already exists" in capsys.readouterr().err
    assert out.is_dir()


def test_interrupted_generation_leaves_no_new_directories(tmp_path, monkeypatch):
    from lerobot_dinov3.experts import parallel

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
        yield

    monkeypatch.setattr(parallel, "attempts", interrupted)
    out = tmp_path / "new" / "parent" / "demos.zarr"
    assert main(["generate", "pusht", "--num-demos", "1", "--out", str(out), "--no-progress"]) == 130
    assert list(tmp_path.iterdir()) == []
