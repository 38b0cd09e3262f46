"""Run the Push-T expert in the evaluation env and record one episode in Diffusion Policy's columns.

Push-T renders its 96x96 frame in less time than one planning step of the expert takes, so unlike the
robosuite tasks the images are simply recorded online from `PushtDPEnv` (the evaluation env itself).

Per frame t (the observation *before* action t, as in DP's replay buffer):
- img: the 96x96x3 frame, state: [agent_x, agent_y, block_x, block_y, block_angle], action: the target,
- keypoint: the T's 8 outline corners (gym-pusht's get_keypoints) plus its centre of gravity (9x2; DP's
  own 9 keypoints came from a sampler, nothing trained here reads them), n_contacts: gym-pusht's count.
Row 0 of `state` is the state the episode was *reset with*, not the body pose read back: gym-pusht's
legacy reset sets the block position before its angle and so moves the body origin, and the converters
(like DP's "train" evaluation) reset from state[0]. Later rows are the body poses as observed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_dinov3.envs.pusht_env import PushtDPEnv, dp_initial_state
from lerobot_dinov3.experts.pusht_expert import PushtExpert
from lerobot_dinov3.features import PUSHT_MAX_STEPS

MIN_LENGTH = 10  # a start that is already (almost) solved is not a demonstration


@dataclass
class PushtRollout:
    success: bool
    img: np.ndarray  # (T, 96, 96, 3) uint8
    state: np.ndarray  # (T, 5)
    action: np.ndarray  # (T, 2)
    keypoint: np.ndarray  # (T, 9, 2)
    n_contacts: np.ndarray  # (T, 1)
    failure: str | None = None

    @property
    def actions(self):
        return self.action


def _keypoints(raw_env) -> np.ndarray:
    corners = raw_env.get_keypoints(raw_env._block_shapes)
    cog = np.array(raw_env.block.local_to_world(raw_env.block.center_of_gravity))
    return np.vstack([corners, cog[None]])


class PushtWorker:
    def __init__(self, render: bool = True, noise_px: float = 1.0):
        self.env = PushtDPEnv()
        self.noise_px = noise_px

    def attempt(self, env_seed: int, rng: np.random.Generator) -> PushtRollout:
        env = self.env
        initial = dp_initial_state(env_seed)
        obs, _ = env.reset(options={"state": initial})
        raw = env._env
        expert = PushtExpert(rng, noise_px=self.noise_px)
        img, state, action, keypoint, contacts = [], [], [], [], []
        info = {"is_success": False}
        failure = "timeout"
        for t in range(PUSHT_MAX_STEPS):
            img.append(obs["pixels"])
            state.append(initial if t == 0 else env.get_state())
            keypoint.append(_keypoints(raw))
            target = expert.act(raw)
            obs, _, terminated, truncated, info = env.step(target)
            action.append(target)
            contacts.append([raw._get_info()["n_contacts"]])
            if info.get("sim_failure"):
                failure = info["sim_failure"]
                break
            if terminated or truncated:
                break
        success = bool(info["is_success"])
        if success:
            failure = None
            if len(action) < MIN_LENGTH:
                success, failure = False, f"solved in {len(action)} steps (trivial start)"
        return PushtRollout(
            success,
            np.asarray(img, dtype=np.uint8),
            np.asarray(state, dtype=np.float32),
            np.asarray(action, dtype=np.float32),
            np.asarray(keypoint, dtype=np.float32),
            np.asarray(contacts, dtype=np.float32),
            failure,
        )

    def close(self):
        self.env.close()
