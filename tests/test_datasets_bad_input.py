"""Every bad input gives one clear message naming file, demo and key, and leaves nothing on disk."""

from __future__ import annotations

import numpy as np
import pytest

from dataset_sources import pusht_arrays, robomimic_demo, write_pusht, write_robomimic
from lerobot_dinov3.cli import main


def demos(n=3, length=8):
    return {f"demo_{i}": robomimic_demo(length, seed=i) for i in range(n)}


def run_convert(capsys, kind, src, root, *extra):
    rc = main(["convert", kind, str(src), "--root", str(root), "--repo-id", "test/bad", "--no-progress", *extra])
    return rc, capsys.readouterr().err


def assert_fails_cleanly(capsys, tmp_path, kind, src, *fragments, extra=()):
    """Exit code 2, a one-line message containing every fragment, and no dataset / temp / parent dir left."""
    out_parent = tmp_path / "new_parent"  # does not exist yet: the converter must not leave it behind
    root = out_parent / "dataset"
    rc, err = run_convert(capsys, kind, src, root, *extra)
    assert rc == 2, err
    message = [line for line in err.splitlines() if line.startswith("lerobot-dinov3 convert: error:")]
    assert len(message) == 1, err
    for fragment in (str(src), *fragments):
        assert fragment in message[0], f"{fragment!r} not in {message[0]!r}"
    assert not out_parent.exists(), f"left behind: {list(out_parent.rglob('*'))[:5]}"
    return message[0]


# ---- robomimic ----


def test_missing_key(tmp_path, capsys):
    d = demos()
    del d["demo_1"]["obs/robot0_eef_quat"]
    src = write_robomimic(tmp_path / "x.hdf5", d)
    assert_fails_cleanly(capsys, tmp_path, "robomimic", src, "data/demo_1/obs/robot0_eef_quat", "missing", "(T, 4)")


@pytest.mark.parametrize(
    "bad, expected_got",
    [(np.zeros((8, 64, 64, 3), np.uint8), "(8, 64, 64, 3) uint8"), (np.zeros((8, 84, 84, 3), np.float32), "float32")],
    ids=["shape", "dtype"],
)
def test_wrong_image_shape_or_dtype(tmp_path, capsys, bad, expected_got):
    d = demos()
    d["demo_2"]["obs/agentview_image"] = bad
    src = write_robomimic(tmp_path / "x.hdf5", d)
    assert_fails_cleanly(capsys, tmp_path, "robomimic", src, "data/demo_2/obs/agentview_image",
                         "expected (T, 84, 84, 3) uint8", expected_got)  # fmt: skip


def test_obs_action_length_mismatch(tmp_path, capsys):
    d = demos()
    d["demo_0"]["actions"] = d["demo_0"]["actions"][:-1]
    src = write_robomimic(tmp_path / "x.hdf5", d)
    assert_fails_cleanly(capsys, tmp_path, "robomimic", src, "data/demo_0/actions", "7 frames", "8")


@pytest.mark.parametrize("key, value", [("actions", np.nan), ("obs/robot0_eef_pos", np.inf), ("states", np.nan)])
def test_nan_or_inf_found_mid_stream(tmp_path, capsys, key, value):
    # demo_2 is only read after demos 0 and 1 were written: the partial dataset must be removed.
    d = demos()
    d["demo_2"][key][5, 0] = value
    src = write_robomimic(tmp_path / "x.hdf5", d)
    assert_fails_cleanly(capsys, tmp_path, "robomimic", src, f"data/demo_2/{key}", "NaN or inf", "frame 5")


@pytest.mark.parametrize("name", ["demo_01", "trajectory_0"])
def test_bad_demo_name(tmp_path, capsys, name):
    d = demos(1)
    d[name] = d.pop("demo_0")
    src = write_robomimic(tmp_path / "x.hdf5", {"demo_0": robomimic_demo(8, 9), **d})
    assert_fails_cleanly(capsys, tmp_path, "robomimic", src, f"data/{name}", "demo_<i>")


def test_missing_env_args(tmp_path, capsys):
    src = write_robomimic(tmp_path / "x.hdf5", demos(), env_args=None)
    assert_fails_cleanly(capsys, tmp_path, "robomimic", src, "env_args", "missing")


def test_mask_names_unknown_demo(tmp_path, capsys):
    src = write_robomimic(tmp_path / "x.hdf5", demos(), masks={"valid": ["demo_7"]})
    assert_fails_cleanly(capsys, tmp_path, "robomimic", src, "mask/valid", "demo_7")


def test_empty_dataset(tmp_path, capsys):
    src = write_robomimic(tmp_path / "x.hdf5", {})
    assert_fails_cleanly(capsys, tmp_path, "robomimic", src, "data", "empty")


def test_truncated_file(tmp_path, capsys):
    src = write_robomimic(tmp_path / "x.hdf5", demos())
    data = src.read_bytes()
    src.write_bytes(data[: len(data) // 2])
    assert_fails_cleanly(capsys, tmp_path, "robomimic", src, "truncated")


def test_not_hdf5(tmp_path, capsys):
    src = tmp_path / "notes.hdf5"
    src.write_text("this is not an hdf5 file\n")
    assert_fails_cleanly(capsys, tmp_path, "robomimic", src, "not a readable HDF5 file")


def test_missing_input_file(tmp_path, capsys):
    assert_fails_cleanly(capsys, tmp_path, "robomimic", tmp_path / "nope.hdf5", "no such file")


def test_output_exists_without_overwrite(tmp_path, capsys):
    src = write_robomimic(tmp_path / "x.hdf5", demos())
    root = tmp_path / "existing"
    root.mkdir()
    (root / "keep.txt").write_text("mine")
    rc, err = run_convert(capsys, "robomimic", src, root)
    assert rc == 2 and str(root) in err and "already exists" in err and "--overwrite" in err
    assert [p.name for p in root.iterdir()] == ["keep.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["existing", "x.hdf5"]


def test_interrupt_leaves_nothing(tmp_path, capsys, monkeypatch):
    """Ctrl-C after some episodes were encoded: exit 130, no dataset, no temp dir."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    original = LeRobotDataset.save_episode
    calls = []

    def interrupted_save(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    monkeypatch.setattr(LeRobotDataset, "save_episode", interrupted_save)
    src = write_robomimic(tmp_path / "x.hdf5", demos(4))
    rc, err = run_convert(capsys, "robomimic", src, tmp_path / "out" / "ds")
    assert rc == 130 and "interrupted" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.hdf5"]


# ---- Push-T ----


def test_pusht_missing_array(tmp_path, capsys):
    arrays = pusht_arrays([5, 6])
    del arrays["data/action"]
    src = write_pusht(tmp_path / "p.zarr", arrays)
    assert_fails_cleanly(capsys, tmp_path, "pusht", src, "data/action", "missing")


def test_pusht_wrong_image_shape(tmp_path, capsys):
    arrays = pusht_arrays([5, 6])
    arrays["data/img"] = arrays["data/img"][:, :84, :84]
    src = write_pusht(tmp_path / "p.zarr", arrays)
    assert_fails_cleanly(capsys, tmp_path, "pusht", src, "data/img", "(N, 96, 96, 3)", "(11, 84, 84, 3)")


def test_pusht_image_out_of_range(tmp_path, capsys):
    arrays = pusht_arrays([5, 6])
    arrays["data/img"][7] /= 255.0  # a 0..1 frame in episode 1 is still in range; make one clearly out of it
    arrays["data/img"][8, 0, 0, 0] = 300.0
    src = write_pusht(tmp_path / "p.zarr", arrays)
    assert_fails_cleanly(capsys, tmp_path, "pusht", src, "data/img (episode 1)", "expected 0..255")


def test_pusht_nan_state(tmp_path, capsys):
    arrays = pusht_arrays([5, 6])
    arrays["data/state"][9, 1] = np.nan
    src = write_pusht(tmp_path / "p.zarr", arrays)
    assert_fails_cleanly(capsys, tmp_path, "pusht", src, "data/state (episode 1)", "NaN or inf", "frame 4")


def test_pusht_length_mismatch(tmp_path, capsys):
    arrays = pusht_arrays([5, 6])
    arrays["data/action"] = arrays["data/action"][:-2]
    src = write_pusht(tmp_path / "p.zarr", arrays)
    assert_fails_cleanly(capsys, tmp_path, "pusht", src, "data/action", "9 frames", "11")


@pytest.mark.parametrize("ends, fragment", [([5, 9], "last end is 9"), ([6, 5], "episode 1 ends at 5"), ([], "empty")])
def test_pusht_bad_episode_ends(tmp_path, capsys, ends, fragment):
    arrays = pusht_arrays([5, 6])
    arrays["meta/episode_ends"] = np.array(ends, dtype=np.int64)
    src = write_pusht(tmp_path / "p.zarr", arrays)
    assert_fails_cleanly(capsys, tmp_path, "pusht", src, "meta/episode_ends", fragment)


def test_pusht_not_zarr(tmp_path, capsys):
    src = tmp_path / "p.zarr"
    src.mkdir()
    (src / "junk.txt").write_text("x")
    assert_fails_cleanly(capsys, tmp_path, "pusht", src, "not a readable zarr group")
