"""Run a robosuite expert without cameras, then re-render the states of the episodes worth keeping.

Rendering two 84x84 cameras costs several physics steps' worth on a CPU, and some attempts fail and are thrown
away, so (as robomimic does for its own datasets) the expert acts in a camera-less sim and only the
successful episodes' states are rendered afterwards, in a second sim built by `make_robosuite_env` with
the evaluation render setting, through `sim.state.observe`: the function the evaluation env's
`reset(options={"state": s})` calls, so the stored images are the images an evaluated policy would see in
those states.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_dinov3.experts.can import CanExpert
from lerobot_dinov3.experts.lift import LiftExpert
from lerobot_dinov3.experts.seeds import model_seed
from lerobot_dinov3.experts.square import SquareExpert
from lerobot_dinov3.features import ROBOMIMIC_IMAGE_SIZE
from lerobot_dinov3.sim.health import SimHealth
from lerobot_dinov3.sim.robosuite_env import make_robosuite_env, robomimic_env_args
from lerobot_dinov3.sim.state import flat_state, observe

EXPERTS = {"lift": LiftExpert, "can": CanExpert, "square": SquareExpert}
MAX_STEPS = 400  # the evaluation horizon; an expert slower than that is not a demo worth keeping
SUCCESS_HOLD = 5  # consecutive successful steps before an episode counts (and ends)
DEFAULT_NOISE = 0.05

# robomimic low-dim keys stored per frame (the ones robosuite 1.5 still computes), plus "object".
LOWDIM_KEYS = (
    "robot0_eef_pos",
    "robot0_eef_quat",
    "robot0_eef_quat_site",
    "robot0_gripper_qpos",
    "robot0_gripper_qvel",
    "robot0_joint_pos",
    "robot0_joint_pos_cos",
    "robot0_joint_pos_sin",
    "robot0_joint_vel",
)
CAMERA_KEYS = ("agentview_image", "robot0_eye_in_hand_image")


@dataclass
class Rollout:
    success: bool
    states: np.ndarray  # (T, D) state *before* each action
    actions: np.ndarray  # (T, 7)
    rewards: np.ndarray  # (T,) sparse success after each action
    failure: str | None = None
    obs: dict[str, np.ndarray] = field(default_factory=dict)  # filled by render_states
    model_file: str = ""  # MJCF XML of the sim the images were rendered in
    env_args: dict | None = None


def run_expert(
    env, task: str, env_seed: int, rng: np.random.Generator, noise: float = DEFAULT_NOISE, max_steps: int = MAX_STEPS
) -> Rollout:
    """One episode from `np.random.seed(env_seed); env.reset()` (the evaluation env's seeding)."""
    np.random.seed(env_seed)
    obs = env.reset()
    expert = EXPERTS[task](env, rng, noise)
    health = SimHealth()
    health.reset(env.sim)
    states, actions, rewards = [], [], []
    streak = 0
    for _ in range(max_steps):
        states.append(flat_state(env))
        action = expert.act(obs)
        try:
            obs, _, _, _ = env.step(action)
        except Exception as exc:  # noqa: BLE001 - an unstable sim just makes this attempt a failure
            return Rollout(
                False, np.array(states), np.array(actions), np.array(rewards), f"{type(exc).__name__}: {exc}"
            )
        actions.append(action)
        success = bool(env._check_success())
        rewards.append(float(success))
        problem = health.check(env.sim)  # before success: an unstable last step does not make a demo
        if problem is not None:
            return Rollout(False, np.array(states), np.array(actions), np.array(rewards), problem)
        streak = streak + 1 if success else 0
        if streak >= SUCCESS_HOLD:
            return Rollout(True, np.array(states), np.array(actions), np.array(rewards))
    return Rollout(False, np.array(states), np.array(actions), np.array(rewards), "timeout")


def render_states(camera_env, states: np.ndarray, render_setting: str = "fast") -> dict[str, np.ndarray]:
    """Observations (images + low-dim) of each flattened state, rendered the way the eval env renders."""
    camera_env.reset()
    frames: dict[str, list] = {}
    for state in states:
        raw = observe(camera_env, render_setting, state)
        for key in (*CAMERA_KEYS, *LOWDIM_KEYS):
            frames.setdefault(key, []).append(np.array(raw[key]))
        frames.setdefault("object", []).append(np.array(raw["object-state"]))
    out = {key: np.stack(values) for key, values in frames.items()}
    for key in CAMERA_KEYS:
        out[key] = out[key].astype(np.uint8)
    return out


class RobosuiteWorker:
    """The two sims of one worker process: camera-less for acting, camera env for rendering."""

    def __init__(
        self, task: str, render_setting: str = "fast", noise: float = DEFAULT_NOISE, render: bool = True, seed: int = 0
    ):
        self.task = task
        self.seed = seed
        self.noise = noise
        self.render_setting = render_setting
        # Same model in both sims (see seeds.model_seed): the cube size of Lift is drawn at build time.
        np.random.seed(model_seed(seed))
        self.env = make_robosuite_env(task, use_cameras=False)
        self.camera_env = None
        if render:
            np.random.seed(model_seed(seed))
            self.camera_env = make_robosuite_env(task, render=render_setting)

    def attempt(self, env_seed: int, rng: np.random.Generator) -> Rollout:
        rollout = run_expert(self.env, self.task, env_seed, rng, self.noise)
        if rollout.success and self.camera_env is not None:
            rollout.obs = render_states(self.camera_env, rollout.states, self.render_setting)
            rollout.model_file = self.camera_env.sim.model.get_xml()
            rollout.env_args = self.env_args()
        return rollout

    def env_args(self) -> dict:
        return robomimic_env_args(self.task, ROBOMIMIC_IMAGE_SIZE, self.render_setting, self.seed)

    def close(self):
        self.env.close()
        if self.camera_env is not None:
            self.camera_env.close()
