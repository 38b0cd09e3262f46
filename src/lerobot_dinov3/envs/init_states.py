"""Initial simulator states stored with a dataset, for evaluating from the dataset's own episodes.

Diffusion Policy's robomimic "train" rows (and so the paper's) evaluate a policy from the initial states of
the training demos; its Push-T train rows are env seeds 0..5 instead (envs/pusht_env.py), which these states
can stand beside. The dataset converters store one initial state per episode in `<dataset
root>/meta/init_states.npz`: one array per episode, named `episode_<episode_index>`, holding that episode's
first simulator state:

- robomimic tasks: robosuite's flattened MuJoCo state (`env.sim.get_state().flatten()`, Lift 32 / Can 71 /
  Square 45 values: time, qpos, qvel),
- pusht_dp: gym-pusht's 5-d `[agent_x, agent_y, block_x, block_y, block_angle]`.

Kept numpy-only: the configs module imports it to validate paths at argument-parsing time.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

INIT_STATES_RELPATH = Path("meta") / "init_states.npz"
_KEY = re.compile(r"^episode_(\d+)$")


def resolve_init_states_path(path: str | Path) -> Path:
    """Accept either the npz file itself or a LeRobotDataset root that contains meta/init_states.npz."""
    path = Path(path).expanduser()
    if path.is_dir():
        path = path / INIT_STATES_RELPATH
    if not path.is_file():
        raise FileNotFoundError(
            f"init states file not found: {path} (expected a .npz file or a dataset root containing "
            f"{INIT_STATES_RELPATH})"
        )
    return path


def save_init_states(path: str | Path, states: dict[int, np.ndarray]) -> Path:
    """Write {episode_index: 1-d state} as meta/init_states.npz (or to `path` when it ends in .npz)."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path / INIT_STATES_RELPATH
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {f"episode_{int(i)}": np.asarray(s, dtype=np.float64).reshape(-1) for i, s in states.items()}
    np.savez(path, **arrays)
    return path


def load_init_states(path: str | Path) -> tuple[list[int], list[np.ndarray]]:
    """Return (episode indices, states), sorted by episode index; a state is a 1-d float64 array."""
    path = resolve_init_states_path(path)
    with np.load(path) as data:
        items = []
        for key in data.files:
            match = _KEY.match(key)
            if match is None:
                raise ValueError(f"{path}: unexpected array name {key!r}; expected 'episode_<index>'")
            items.append((int(match.group(1)), np.asarray(data[key], dtype=np.float64).reshape(-1)))
    if not items:
        raise ValueError(f"{path} holds no episode_<i> arrays")
    items.sort(key=lambda kv: kv[0])
    return [i for i, _ in items], [s for _, s in items]


def pick_init_state(states: list[np.ndarray], seed: int) -> tuple[int, np.ndarray]:
    """The state evaluated for a given episode seed: position `seed % len(states)` in episode order.

    lerobot-eval seeds episode k with `--seed + k`, so `--seed=0 --eval.n_episodes=N` runs the first N
    stored episodes once each, in order.
    """
    position = int(seed) % len(states)
    return position, states[position]


def requested_init_state(options: dict, states: list[np.ndarray] | None, seed: int | None):
    """The stored initial state a `reset(seed, options)` asks for, as (position, state), or (None, None).

    `options={"episode_index": i}` picks episode i's state; otherwise, when the env was given
    init_states_path, the seed picks one (see `pick_init_state`); otherwise the env draws its own."""
    if options.get("episode_index") is not None:
        if states is None:
            raise ValueError("reset(options={'episode_index': ...}) needs init_states_path")
        position = int(options["episode_index"])
        return position, states[position]
    if states is not None and seed is not None:
        return pick_init_state(states, seed)
    return None, None
