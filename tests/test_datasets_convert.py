"""`lerobot-dinov3 convert` round trips: every frame of the LeRobotDataset equals its source frame.

Video tolerance: LeRobot encodes AV1 (libsvtav1, crf 30, yuv420p). On these 84x84 / 96x96 test images
the per-frame mean absolute error measured <= 2.9 / 255 (single pixels at sharp colour edges reach ~86,
from 4:2:0 chroma subsampling), so the check is a per-frame mean <= VIDEO_MEAN_TOL / 255, plus each
decoded frame must be closer to its own source frame than to its neighbours (catches shifted frames).
--images stores PNG in parquet and must be exact.
"""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from dataset_sources import pusht_arrays, robomimic_demo, write_pusht, write_robomimic
from lerobot_dinov3 import features as layout
from lerobot_dinov3.cli import main

VIDEO_MEAN_TOL = 6.0
ROBOMIMIC_LENGTHS = [9, 14, 11, 8, 12, 10, 13, 9, 10, 12, 11]  # 11 demos: hdf5 lists demo_10 before demo_2
PUSHT_LENGTHS = [12, 9, 15, 10]


@pytest.fixture(scope="module")
def robomimic_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("src") / "image.hdf5"
    demos = {f"demo_{i}": robomimic_demo(n, seed=i) for i, n in enumerate(ROBOMIMIC_LENGTHS)}
    order = [10, 3, 0, 7, 1, 9, 2, 4, 8, 5, 6]  # written out of order on purpose
    masks = {"train": [f"demo_{i}" for i in (0, 1, 2, 4, 5, 6, 7, 8, 10)], "valid": ["demo_3", "demo_9"],
             "20_percent": ["demo_1", "demo_8"]}  # fmt: skip
    write_robomimic(path, {f"demo_{i}": demos[f"demo_{i}"] for i in order}, masks=masks)
    return path


@pytest.fixture(scope="module")
def pusht_file(tmp_path_factory):
    return write_pusht(tmp_path_factory.mktemp("src") / "pusht.zarr", pusht_arrays(PUSHT_LENGTHS))


def convert(kind, src, root, *extra):
    assert main(["convert", kind, str(src), "--root", str(root), "--repo-id", f"test/{kind}", "--no-progress",
                 *extra]) == 0  # fmt: skip
    return root


@pytest.fixture(scope="module", params=["video", "images"])
def robomimic_converted(request, robomimic_file, tmp_path_factory):
    root = tmp_path_factory.mktemp("out") / "robomimic"
    return request.param, convert("robomimic", robomimic_file, root, f"--{request.param}")


@pytest.fixture(scope="module", params=["video", "images"])
def pusht_converted(request, pusht_file, tmp_path_factory):
    root = tmp_path_factory.mktemp("out") / "pusht"
    return request.param, convert("pusht", pusht_file, root, f"--{request.param}")


def load(root, repo_id):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


def to_hwc_uint8_float(tensor) -> np.ndarray:
    return tensor.permute(1, 2, 0).numpy().astype(np.float64) * 255.0


def check_image(mode, decoded, episode_src, t):
    src = episode_src[t].astype(np.float64)
    err = np.abs(decoded - src).mean()
    if mode == "images":
        assert np.array_equal(np.rint(decoded), src), f"frame {t}: embedded image differs"
        return
    assert err <= VIDEO_MEAN_TOL, f"frame {t}: mean abs error {err:.2f}/255 over codec tolerance"
    for other in (t - 1, t + 1):
        if 0 <= other < len(episode_src):
            assert err < np.abs(decoded - episode_src[other]).mean(), f"frame {t} looks like frame {other}"


def test_robomimic_every_frame_matches_source(robomimic_converted, robomimic_file):
    mode, root = robomimic_converted
    ds = load(root, "test/robomimic")
    assert ds.num_episodes == len(ROBOMIMIC_LENGTHS) and len(ds) == sum(ROBOMIMIC_LENGTHS)
    assert ds.fps == layout.ROBOMIMIC_FPS
    with h5py.File(robomimic_file) as f:
        expected_index = 0
        for ep, length in enumerate(ROBOMIMIC_LENGTHS):  # episode k must be demo_k (numeric order)
            demo = f[f"data/demo_{ep}"]
            images = {feat: demo[f"obs/{cam}_image"][()] for cam, feat in layout.ROBOMIMIC_CAMERAS.items()}
            state = np.concatenate([demo[f"obs/{k}"][()] for k in layout.ROBOMIMIC_STATE_KEYS], axis=1)
            for t in range(length):
                item = ds[expected_index]
                assert int(item["episode_index"]) == ep and int(item["frame_index"]) == t
                for feat, src in images.items():
                    check_image(mode, to_hwc_uint8_float(item[feat]), src, t)
                np.testing.assert_array_equal(item[layout.STATE_KEY].numpy(), state[t].astype(np.float32))
                np.testing.assert_array_equal(item[layout.ACTION_KEY].numpy(), demo["actions"][t].astype(np.float32))
                assert item["task"] == layout.ROBOMIMIC_TASK_DESCRIPTIONS["lift"]
                expected_index += 1


def test_robomimic_metadata(robomimic_converted, robomimic_file):
    mode, root = robomimic_converted
    info = json.loads((root / "meta/info.json").read_text())
    for key, spec in layout.robomimic_features("delta").items():
        got = info["features"][key]
        assert got["dtype"] == ("image" if mode == "images" and spec["dtype"] == "video" else spec["dtype"])
        assert tuple(got["shape"]) == spec["shape"] and got["names"] == spec["names"]
        assert got["dtype"] != "float64"
    inits = np.load(root / "meta/init_states.npz")
    with h5py.File(robomimic_file) as f:
        for ep in range(len(ROBOMIMIC_LENGTHS)):
            np.testing.assert_array_equal(inits[f"episode_{ep}"], f[f"data/demo_{ep}/states"][0])  # float64, exact
            assert inits[f"episode_{ep}"].dtype == np.float64
            xml = (root / f"meta/model_files/episode_{ep}.xml").read_text()
            assert xml == f[f"data/demo_{ep}"].attrs["model_file"]
        assert json.loads((root / "meta/env_args.json").read_text()) == json.loads(f["data"].attrs["env_args"])
    splits = json.loads((root / "meta/splits.json").read_text())
    assert splits == {"train": [0, 1, 2, 4, 5, 6, 7, 8, 10], "valid": [3, 9], "20_percent": [1, 8]}
    conversion = json.loads((root / "meta/conversion.json").read_text())
    assert conversion["action_space"] == "delta" and conversion["frames"] == sum(ROBOMIMIC_LENGTHS)
    assert not list(root.parent.glob(".robomimic.partial-*")), "temporary build dir left behind"


def test_robomimic_demo_numbers_with_gaps_convert_in_numeric_order(tmp_path):
    """Filtered or merged robomimic files skip numbers; robomimic's loaders sort by the number, and so do we."""
    numbers, lengths = [0, 1, 2, 10], [9, 12, 8, 11]
    demos = {f"demo_{i}": robomimic_demo(n, seed=i) for i, n in zip(numbers, lengths, strict=True)}
    masks = {"train": ["demo_10", "demo_0", "demo_2"], "valid": ["demo_1"], "subset": ["demo_10"]}
    src = write_robomimic(tmp_path / "gaps.hdf5", {k: demos[k] for k in ("demo_10", "demo_2", "demo_0", "demo_1")},
                          masks=masks)  # fmt: skip
    root = convert("robomimic", src, tmp_path / "out", "--images")
    ds = load(root, "test/robomimic")
    assert ds.num_episodes == 4 and len(ds) == sum(lengths)
    index = 0
    for ep, (number, length) in enumerate(zip(numbers, lengths, strict=True)):
        demo = demos[f"demo_{number}"]
        for t in range(length):
            item = ds[index]
            assert int(item["episode_index"]) == ep and int(item["frame_index"]) == t
            np.testing.assert_array_equal(item[layout.ACTION_KEY].numpy(), demo["actions"][t].astype(np.float32))
            check_image("images", to_hwc_uint8_float(item["observation.images.agentview"]),
                        demo["obs/agentview_image"], t)  # fmt: skip
            index += 1
    assert json.loads((root / "meta/splits.json").read_text()) == {"train": [0, 2, 3], "valid": [1], "subset": [3]}
    assert json.loads((root / "meta/source_demos.json").read_text()) == {
        "episodes": ["demo_0", "demo_1", "demo_2", "demo_10"]
    }
    inits = np.load(root / "meta/init_states.npz")
    np.testing.assert_array_equal(inits["episode_3"], demos["demo_10"]["states"][0])


def test_pusht_every_frame_matches_source(pusht_converted, pusht_file):
    mode, root = pusht_converted
    ds = load(root, "test/pusht")
    arrays = pusht_arrays(PUSHT_LENGTHS)
    assert ds.num_episodes == len(PUSHT_LENGTHS) and ds.fps == layout.PUSHT_FPS
    ends = arrays["meta/episode_ends"]
    starts = np.concatenate([[0], ends[:-1]])
    for i in range(len(ds)):
        item = ds[i]
        ep = int(item["episode_index"])
        t = int(item["frame_index"])
        assert starts[ep] + t == i
        episode_imgs = arrays["data/img"][starts[ep] : ends[ep]].astype(np.uint8)
        check_image(mode, to_hwc_uint8_float(item[layout.PUSHT_IMAGE_KEY]), episode_imgs, t)
        np.testing.assert_array_equal(item[layout.STATE_KEY].numpy(), arrays["data/state"][i, :2])
        np.testing.assert_array_equal(item[layout.ACTION_KEY].numpy(), arrays["data/action"][i])
        assert item["task"] == layout.PUSHT_TASK_DESCRIPTION
    info = json.loads((root / "meta/info.json").read_text())
    for key, spec in layout.pusht_features().items():
        assert tuple(info["features"][key]["shape"]) == spec["shape"]
    inits = np.load(root / "meta/init_states.npz")
    for ep in range(len(PUSHT_LENGTHS)):
        np.testing.assert_array_equal(inits[f"episode_{ep}"], arrays["data/state"][starts[ep]])
        assert inits[f"episode_{ep}"].shape == (5,)
    splits = json.loads((root / "meta/splits.json").read_text())
    assert sorted(splits["train"] + splits["valid"]) == list(range(len(PUSHT_LENGTHS))) and len(splits["valid"]) == 1


def test_pusht_validation_split_follows_diffusion_policy():
    from lerobot_dinov3.datasets.pusht_source import dp_validation_episodes

    # DP: max(1, round(0.02 N)) episodes, rng = default_rng(42), choice without replacement.
    assert len(dp_validation_episodes(206)) == 4
    assert dp_validation_episodes(206) == sorted(np.random.default_rng(42).choice(206, 4, replace=False).tolist())


def test_overwrite_replaces_finished_dataset(robomimic_file, tmp_path):
    root = convert("robomimic", robomimic_file, tmp_path / "ds", "--images")
    (root / "marker").write_text("old")
    convert("robomimic", robomimic_file, root, "--images", "--overwrite")
    assert not (root / "marker").exists() and (root / "meta/info.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]


def test_cli_help_lists_convert(capsys):
    with pytest.raises(SystemExit):
        main(["convert", "--help"])
    out = capsys.readouterr().out
    assert "robomimic" in out and "pusht" in out


def test_conversion_never_forks_this_process(robomimic_file, tmp_path):
    """Two cameras, so LeRobot would encode them in a forked process pool; a child forked from this
    multi-threaded process can deadlock for good. The converter encodes them in this process instead."""
    import os

    forks = []
    os.register_at_fork(before=lambda: forks.append(os.getpid()))
    convert("robomimic", robomimic_file, tmp_path / "robomimic", "--video")
    assert forks == [], "the conversion forked this process"
