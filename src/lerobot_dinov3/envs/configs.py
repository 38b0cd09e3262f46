"""`--env.type=robomimic` and `--env.type=pusht_dp`: the plugin's EnvConfig choices.

LIGHT on purpose: LeRobot imports the plugin, and so this module, at the start of every script. Nothing
here imports robosuite, mujoco, gym-pusht or pygame; `create_envs` imports the env modules only when envs
are actually built, and the simulators themselves are created inside each vector-env worker.

Evaluating from dataset initial states: pass `--env.init_states_path=<dataset root or .npz>`; the episode
seeded `s` then starts from stored state number `s % n_states` (in episode-index order), so `--seed=0
--eval.n_episodes=N` replays the first N dataset episodes' initial states. That is Diffusion Policy's robomimic
"train" rows (`train_start_idx: 0`). Without it, seeds give the env's own seeded initial states: the "test"
rows (`--seed=100000`), and on Push-T also Diffusion Policy's train rows (its `PushTImageRunner` seeds the env
with 0..5: `--seed=0 --eval.n_episodes=6`, no init_states_path).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from typing import ClassVar

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig

from lerobot_dinov3 import features as layout
from lerobot_dinov3.envs.init_states import resolve_init_states_path
from lerobot_dinov3.extras import require_extra
from lerobot_dinov3.sim.render import RENDER_SETTINGS  # light: mujoco is imported lazily there

_FEATURE_TYPES = {"video": FeatureType.VISUAL, "image": FeatureType.VISUAL}


def _policy_features(dataset_features: dict[str, dict], env_keys: dict[str, str]) -> dict[str, PolicyFeature]:
    """env key -> PolicyFeature (HWC images, as EnvConfig wants), shapes taken from the dataset layout."""
    out = {}
    for env_key, ds_key in env_keys.items():
        spec = dataset_features[ds_key]
        if spec["dtype"] in _FEATURE_TYPES:
            ftype = FeatureType.VISUAL
        elif ds_key == layout.ACTION_KEY:
            ftype = FeatureType.ACTION
        else:
            ftype = FeatureType.STATE
        out[env_key] = PolicyFeature(type=ftype, shape=tuple(spec["shape"]))
    return out


def robomimic_env_keys() -> dict[str, str]:
    """Env observation key -> dataset key. LeRobot maps `pixels[<cam>]` to `observation.images.<cam>`
    itself, so the dataset camera keys must be exactly that; checked here once."""
    keys = {}
    for cam, ds_key in layout.ROBOMIMIC_CAMERAS.items():
        if ds_key != f"observation.images.{cam}":
            raise AssertionError(f"features.ROBOMIMIC_CAMERAS[{cam!r}] must be 'observation.images.{cam}'")
        keys[f"pixels/{cam}"] = ds_key
    keys["agent_pos"] = layout.STATE_KEY
    keys[layout.ACTION_KEY] = layout.ACTION_KEY
    return keys


def pusht_env_keys() -> dict[str, str]:
    return {"pixels": layout.PUSHT_IMAGE_KEY, "agent_pos": layout.STATE_KEY, layout.ACTION_KEY: layout.ACTION_KEY}


def _check_positive(name: str, value: int) -> None:
    if not isinstance(value, int) or value < 1:
        raise ValueError(f"--env.{name} must be a positive integer, got {value!r}")


class _GymKwargsFromFields:
    """`gym_kwargs` (what LeRobot and `create_envs` pass to the env's constructor) read from the config's
    fields: the ones both envs take, plus each env's own table (env keyword -> config field)."""

    _SHARED_GYM_KWARGS = ("episode_length", "init_states_path")
    _GYM_KWARGS: ClassVar[dict[str, str]] = {}

    @property
    def gym_kwargs(self) -> dict:
        names = {**{name: name for name in self._SHARED_GYM_KWARGS}, **self._GYM_KWARGS}
        return {kwarg: getattr(self, name) for kwarg, name in names.items()}


@EnvConfig.register_subclass("robomimic")
@dataclass
class RobomimicEnvConfig(_GymKwargsFromFields, EnvConfig):
    """robosuite Lift / PickPlaceCan / NutAssemblySquare with robomimic's observations.

    task: one of lift|can|square, or a comma-separated list evaluated one after the other (one suite per
    task, named robomimic_<task>; all share the same observation/action layout, so one policy fits all).
    """

    task: str = "lift"
    fps: int = layout.ROBOMIMIC_FPS
    # The flag's name; the env calls it `action_mode` (its `action_space` is the gym Box). delta: 7-d OSC
    # delta (robomimic ph); abs: 10-d position + rotation_6d + gripper.
    action_space: str = "delta"
    episode_length: int = layout.ROBOMIMIC_MAX_STEPS
    render: str = "fast"  # sim/render.py; must match how the training demos were rendered
    init_states_path: str | None = None  # dataset root or .npz with episode_<i> states ("train" rows)
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)
    _GYM_KWARGS: ClassVar[dict[str, str]] = {"action_mode": "action_space", "render_setting": "render"}

    def __post_init__(self):
        tasks = self.tasks
        unknown = [t for t in tasks if t not in layout.ROBOMIMIC_TASKS]
        if not tasks or unknown:
            raise ValueError(
                f"--env.task={self.task!r}: unknown robomimic task {unknown or self.task!r}; "
                f"valid tasks: {', '.join(layout.ROBOMIMIC_TASKS)} (or a comma-separated list of them)"
            )
        if self.action_space not in layout.ROBOMIMIC_ACTION_DIMS:
            raise ValueError(
                f"--env.action_space={self.action_space!r} is not valid; choose one of "
                f"{', '.join(layout.ROBOMIMIC_ACTION_DIMS)}"
            )
        if self.fps != layout.ROBOMIMIC_FPS:
            raise ValueError(f"--env.fps={self.fps}: the robomimic tasks run at {layout.ROBOMIMIC_FPS} Hz only")
        _check_positive("episode_length", self.episode_length)
        if self.render not in RENDER_SETTINGS:
            raise ValueError(f"--env.render={self.render!r} is not valid; choose one of {', '.join(RENDER_SETTINGS)}")
        if self.init_states_path is not None:
            if len(tasks) > 1:
                raise ValueError("--env.init_states_path belongs to one dataset, so it needs a single --env.task")
            self.init_states_path = str(resolve_init_states_path(self.init_states_path))
        keys = robomimic_env_keys()
        self.features = _policy_features(layout.robomimic_features(self.action_space), keys)
        self.features_map = dict(keys)

    @property
    def tasks(self) -> list[str]:
        return [t.strip() for t in str(self.task).split(",") if t.strip()]

    def create_envs(self, n_envs: int, use_async_envs: bool = False):
        require_extra("sim", "--env.type=robomimic", ("robosuite", "mujoco", "scipy"))
        from lerobot_dinov3.envs.robomimic_env import make_robomimic_env
        from lerobot_dinov3.envs.vector import build_vector_env

        return {
            f"{self.type}_{task}": {
                0: build_vector_env(
                    partial(make_robomimic_env, task=task, **self.gym_kwargs),
                    n_envs,
                    use_async_envs,
                    preload=("lerobot_dinov3.envs.robomimic_env", "robosuite"),
                )
            }
            for task in self.tasks
        }


@EnvConfig.register_subclass("pusht_dp")
@dataclass
class PushtDPEnvConfig(_GymKwargsFromFields, EnvConfig):
    """gym-pusht under Diffusion Policy's protocol: 96x96 image, 2-d agent position, absolute 2-d actions,
    300 steps, success at coverage > 0.95, DP score (max clip(coverage/0.95)) as reward/`info["score"]`."""

    task: str = "PushT-v0"
    fps: int = layout.PUSHT_FPS
    episode_length: int = layout.PUSHT_MAX_STEPS
    visualization_size: int = 384  # size of the rendered video frames only; observations stay 96x96
    # dataset root or .npz with 5-d episode_<i> states: the demos' own starts (DP's Push-T train rows are seeds 0..5)
    init_states_path: str | None = None
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)
    _GYM_KWARGS: ClassVar[dict[str, str]] = {"visualization_size": "visualization_size"}

    def __post_init__(self):
        if self.task != "PushT-v0":
            raise ValueError(f"--env.task={self.task!r}: pusht_dp has a single task; valid tasks: PushT-v0")
        if self.fps != layout.PUSHT_FPS:
            raise ValueError(f"--env.fps={self.fps}: Push-T runs at {layout.PUSHT_FPS} Hz only")
        _check_positive("episode_length", self.episode_length)
        _check_positive("visualization_size", self.visualization_size)
        if self.init_states_path is not None:
            self.init_states_path = str(resolve_init_states_path(self.init_states_path))
        keys = pusht_env_keys()
        self.features = _policy_features(layout.pusht_features(), keys)
        self.features_map = dict(keys)

    def create_envs(self, n_envs: int, use_async_envs: bool = False):
        require_extra("sim", "--env.type=pusht_dp", ("gym_pusht", "pymunk"))
        from lerobot_dinov3.envs.pusht_env import make_pusht_env
        from lerobot_dinov3.envs.vector import build_vector_env

        factory = partial(make_pusht_env, **self.gym_kwargs)
        return {
            self.type: {
                0: build_vector_env(factory, n_envs, use_async_envs, preload=("lerobot_dinov3.envs.pusht_env",))
            }
        }
