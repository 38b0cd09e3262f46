"""A simulator failure inside LeRobot's own evaluation loop: that episode counts as failed, the run ends.

Two robomimic Lift sub-envs whose success check is forced to pass from step 2 on; the first episode's
simulation is made to blow up (NaN velocities, as MuJoCo sees an unstable integration) just before that
step. LeRobot's `eval_policy` must finish, count that episode as a failure and the healthy one as a
success, i.e. pc_success == 50.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from lerobot_dinov3.envs.configs import RobomimicEnvConfig
from lerobot_dinov3.envs.robomimic_env import RobomimicEnv
from lerobot_dinov3.envs.vector import build_vector_env

FAULTY_SEED = 1000


class FaultyLift(RobomimicEnv):
    def reset(self, *, seed=None, options=None):
        self._inject = seed == FAULTY_SEED
        return super().reset(seed=seed, options=options)

    def is_success(self) -> bool:
        return self._t >= 2

    def step(self, action):
        if self._inject and self._t == 1:
            self.sim_env.sim.data.qvel[:] = np.nan
        return super().step(action)


def make_faulty_lift(**kwargs):
    return FaultyLift(task="lift", **kwargs)


def test_sim_failure_counts_as_failed_episode(monkeypatch, tmp_path, caplog):
    import torch
    from lerobot.policies.factory import make_pre_post_processors
    from lerobot.scripts.lerobot_eval import eval_policy

    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy
    from tiny_policy import made_up_stats, tiny_policy_config

    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    env_cfg = RobomimicEnvConfig(task="lift", episode_length=6)
    torch.manual_seed(0)
    config = tiny_policy_config(env_cfg)
    policy = DiffusionDinov3Policy(config)
    pre, post = make_pre_post_processors(config, dataset_stats=made_up_stats(config))
    env_pre, env_post = env_cfg.get_env_processors()
    vec = build_vector_env(partial(make_faulty_lift, episode_length=6), n_envs=2, use_async=False)
    try:
        with caplog.at_level("WARNING", logger="lerobot_dinov3.envs.robomimic_env"):
            info = eval_policy(vec, policy, env_pre, env_post, pre, post, n_episodes=2, start_seed=FAULTY_SEED)
    finally:
        vec.close()
    episodes = info["per_episode"]
    assert [e["seed"] for e in episodes] == [FAULTY_SEED, FAULTY_SEED + 1]
    assert [e["success"] for e in episodes] == [False, True]
    assert info["aggregated"]["pc_success"] == 50.0
    assert "simulator failure at step 2" in caplog.text and "BADQVEL" in caplog.text
