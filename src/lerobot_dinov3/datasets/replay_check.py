"""`lerobot-dinov3 replay ROOT`: replay a converted dataset's episodes in its simulator, open loop, and compare.

A policy can only learn a task from data its evaluation env agrees with. This check catches a data/env mismatch in
minutes, before hours of training: each episode is reset from its stored initial state (meta/init_states.npz) and
driven by the dataset's own actions, and at every frame the env's observation is compared with the dataset's
frame (the state exactly, the images up to video compression). An action recorded one frame off, a state in other
units, an image flipped or in another colour order, or an env whose dynamics differ from the demos' all show as a
growing difference or as a replay that does not reach the demo's success.

    lerobot-dinov3 replay data/pusht --episodes 10        # Push-T (pusht_dp)
    lerobot-dinov3 replay data/lift --episodes 5          # robomimic, absolute or delta actions

Open-loop replay of a robomimic demo is exact only as far as the simulator is deterministic; the demos this
package writes are replayed in the same sim code and reproduce (tests/test_datasets_abs.py). Exit status 1 if an
episode fails or its first frame differs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_dinov3 import features as layout
from lerobot_dinov3.errors import UserError
from lerobot_dinov3.extras import require_extra

# Mean absolute difference (0-255 scale) between a decoded video frame and the env's render of the same state:
# AV1 at CRF 30 on 84-96 px frames leaves ~1-3; another scene, camera or channel order leaves tens.
IMAGE_TOLERANCE = 8.0
# State difference allowed at the first frame, where env and dataset hold the same simulator state.
STATE_TOLERANCE = 1e-3


@dataclass
class EpisodeReplay:
    episode: int
    frames: int
    success: bool  # the replay reached the task's success at some step
    first_state_error: float  # max |env state - dataset state| at frame 0
    first_image_error: float  # mean |env image - dataset image| at frame 0, worst camera
    max_state_error: float  # over the replayed frames (drift: open loop)
    max_image_error: float
    final_coverage: float | None = None  # Push-T only

    @property
    def agrees(self) -> bool:
        return self.first_state_error <= STATE_TOLERANCE and self.first_image_error <= IMAGE_TOLERANCE


def dataset_task(root: Path) -> tuple[str, str | None]:
    """(env type, robomimic task) of a converted dataset, from what the converter wrote."""
    info_path = root / "meta" / "info.json"
    if not info_path.is_file():
        raise UserError(f"{root} is not a converted LeRobot dataset (no meta/info.json)")
    info = json.loads(info_path.read_text())
    if layout.PUSHT_IMAGE_KEY in info.get("features", {}):
        return "pusht_dp", None
    env_args = root / "meta" / "env_args.json"
    if not env_args.is_file():
        raise UserError(f"{env_args}: missing; expected the robomimic env description `lerobot-dinov3 convert` writes")
    env_name = json.loads(env_args.read_text()).get("env_name")
    tasks = {name: task for task, name in layout.ROBOMIMIC_TASKS.items()}
    if env_name not in tasks:
        raise UserError(f"{env_args}: env_name {env_name!r} is not one of {', '.join(sorted(tasks))}")
    return "robomimic", tasks[env_name]


def _make_env(env_type: str, task: str | None, action_dim: int):
    if env_type == "pusht_dp":
        from lerobot_dinov3.envs.pusht_env import PushtDPEnv

        return PushtDPEnv()
    from lerobot_dinov3.envs.robomimic_env import RobomimicEnv

    by_dim = {d: name for name, d in layout.ROBOMIMIC_ACTION_DIMS.items()}
    return RobomimicEnv(task=task, action_mode=by_dim[action_dim])


def _images(obs: dict, env_type: str) -> dict[str, np.ndarray]:
    if env_type == "pusht_dp":
        return {layout.PUSHT_IMAGE_KEY: obs["pixels"]}
    return {layout.ROBOMIMIC_CAMERAS[cam]: image for cam, image in obs["pixels"].items()}


def _frame_image(frame: dict, key: str) -> np.ndarray:
    """A dataset frame's image as HWC uint8 (LeRobotDataset returns CHW floats in [0, 1])."""
    image = frame[key].numpy()
    return np.clip(np.round(np.moveaxis(image, 0, -1) * 255.0), 0, 255).astype(np.uint8)


def replay(root: Path, episodes: int, image_every: int = 10, progress=None) -> list[EpisodeReplay]:
    """Replay the first `episodes` episodes of the dataset at `root`; images compared every `image_every` frames."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_dinov3.envs.init_states import load_init_states

    root = Path(root).resolve()
    env_type, task = dataset_task(root)
    try:
        indices, states = load_init_states(root)
    except (FileNotFoundError, ValueError) as err:
        raise UserError(f"{root}: {err}") from None
    initial = dict(zip(indices, states, strict=True))
    dataset = LeRobotDataset(f"local/{root.name}", root=root, video_backend="pyav")
    action_dim = int(dataset.meta.features[layout.ACTION_KEY]["shape"][0])
    env = _make_env(env_type, task, action_dim)
    results = []
    try:
        for episode in range(min(episodes, dataset.meta.total_episodes)):
            if episode not in initial:
                raise UserError(f"{root / 'meta' / 'init_states.npz'}: no initial state for episode {episode}")
            start = int(dataset.meta.episodes["dataset_from_index"][episode])
            end = int(dataset.meta.episodes["dataset_to_index"][episode])
            results.append(_replay_episode(env, env_type, dataset, episode, start, end, initial[episode], image_every))
            if progress is not None:
                progress(results[-1])
    finally:
        env.close()
    return results


def _replay_episode(env, env_type, dataset, episode, start, end, state, image_every) -> EpisodeReplay:
    table = dataset.hf_dataset
    actions = np.stack([np.asarray(a, dtype=np.float64) for a in table[start:end][layout.ACTION_KEY]])
    data_states = np.stack([np.asarray(s, dtype=np.float64) for s in table[start:end][layout.STATE_KEY]])
    obs, _ = env.reset(options={"state": state})
    state_errors, image_errors, success, info = [], {}, False, {}
    for t in range(end - start):
        state_errors.append(float(np.max(np.abs(np.asarray(obs["agent_pos"], dtype=np.float64) - data_states[t]))))
        if t % image_every == 0:
            frame = dataset[start + t]
            image_errors[t] = max(
                float(np.mean(np.abs(image.astype(np.float64) - _frame_image(frame, key).astype(np.float64))))
                for key, image in _images(obs, env_type).items()
            )
        obs, _, terminated, truncated, info = env.step(actions[t])
        success = success or bool(info.get("is_success", False))
        if terminated or truncated:
            break
    return EpisodeReplay(
        episode=episode,
        frames=end - start,
        success=success,
        first_state_error=state_errors[0],
        first_image_error=image_errors[0],
        max_state_error=max(state_errors),
        max_image_error=max(image_errors.values()),
        final_coverage=float(info["coverage"]) if env_type == "pusht_dp" and "coverage" in info else None,
    )


# ---- the command ------------------------------------------------------------------------------------------


def add_arguments(parser) -> None:
    parser.add_argument("root", type=Path, metavar="ROOT", help="a dataset written by `lerobot-dinov3 convert`")
    parser.add_argument("--episodes", type=int, default=5, help="replay the first N episodes (default %(default)s)")
    parser.add_argument(
        "--image-every", type=int, default=10, help="compare images every N frames (default %(default)s)"
    )


def run(args) -> int:
    require_extra("sim", "the replay in the simulator")
    if args.episodes <= 0 or args.image_every <= 0:
        raise UserError(f"--episodes and --image-every must be positive, got {args.episodes}, {args.image_every}")

    def show(r: EpisodeReplay) -> None:
        coverage = f", final coverage {r.final_coverage:.2f}" if r.final_coverage is not None else ""
        print(
            f"episode {r.episode}: {r.frames} frames, {'success' if r.success else 'FAILED'}{coverage}; frame 0: state "
            f"{r.first_state_error:.2g}, image {r.first_image_error:.1f}/255; worst: state {r.max_state_error:.2g}, "
            f"image {r.max_image_error:.1f}/255" + ("" if r.agrees else "  <- the env does not match the data"),
            flush=True,
        )

    results = replay(args.root, args.episodes, args.image_every, progress=show)
    ok = [r for r in results if r.success and r.agrees]
    print(
        f"replay: {len(ok)}/{len(results)} episodes reach success from their own initial state with the data's "
        f"actions, and match its first frame (state within {STATE_TOLERANCE:g}, images within "
        f"{IMAGE_TOLERANCE:g}/255)"
    )
    return 0 if len(ok) == len(results) else 1
