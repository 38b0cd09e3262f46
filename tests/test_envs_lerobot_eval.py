"""The real `lerobot-eval` console script on the plugin's envs, sync and async, with a tiny random policy.

Three runs: robomimic lift,can,square (one suite per task) sync with delta actions, robomimic can async
(`--eval.batch_size=2 --eval.use_async_envs=true`, forkserver workers) with abs actions, and pusht_dp async
(the sync vector env is the robomimic run's; Push-T's env in this process is test_envs_pusht.py's). A fourth
evaluates the policy an earlier `main` wrote (test_written_by_earlier_main.py) from the initial states of the
dataset it wrote ("train" rows; Lift with abs actions). Each evaluates 2 episodes per task with a short
`--env.episode_length` and must write eval_info.json (with pc_success) and one video per episode.
The subprocesses are started together by a module fixture and run concurrently, because each spends
most of its time importing torch/LeRobot and building simulators.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import lerobot_script, run_concurrently
from test_written_by_earlier_main import DATASET as EARLIER_DATASET
from test_written_by_earlier_main import POLICY as EARLIER_POLICY
from tiny_policy import save_tiny_policy

pytestmark = pytest.mark.slow

ROBOMIMIC_TASKS = ("lift", "can", "square")
EPISODE_LENGTH = 6
TIMEOUT_S = 420

RUNS = {
    "robomimic_sync": dict(env="robomimic", tasks=ROBOMIMIC_TASKS, action_space="delta", batch_size=1, use_async=False),
    "robomimic_async": dict(env="robomimic", tasks=("can",), action_space="abs", batch_size=2, use_async=True),
    "pusht_async": dict(env="pusht_dp", batch_size=2, use_async=True),
    "written_by_c89249e": dict(env="robomimic", action_space="abs", batch_size=1, use_async=False),
}


def _policy_dirs(root: Path) -> dict[str, Path]:
    from lerobot_dinov3.envs.configs import PushtDPEnvConfig, RobomimicEnvConfig

    return {
        "delta": save_tiny_policy(root / "robomimic_delta", RobomimicEnvConfig(action_space="delta")),
        "abs": save_tiny_policy(root / "robomimic_abs", RobomimicEnvConfig(action_space="abs")),
        "pusht": save_tiny_policy(root / "pusht", PushtDPEnvConfig(), state_range=(0, 512), action_range=(0, 512)),
    }


@pytest.fixture(scope="module")
def eval_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("lerobot_eval")
    policies = _policy_dirs(root)
    commands = {}
    for name, run in RUNS.items():
        args = [lerobot_script("lerobot-eval"), f"--env.type={run['env']}", f"--env.episode_length={EPISODE_LENGTH}"]
        if name == "written_by_c89249e":
            args += [f"--policy.path={EARLIER_POLICY}", "--env.task=lift", "--env.action_space=abs",
                     f"--env.init_states_path={EARLIER_DATASET}", "--seed=0"]  # fmt: skip
        elif run["env"] == "robomimic":
            args += [f"--policy.path={policies[run['action_space']]}", f"--env.task={','.join(run['tasks'])}",
                     f"--env.action_space={run['action_space']}"]  # fmt: skip
        else:
            args += [f"--policy.path={policies['pusht']}"]
        commands[name] = args + [
            "--policy.device=cpu",
            "--eval.n_episodes=2",
            f"--eval.batch_size={run['batch_size']}",
            f"--eval.use_async_envs={str(run['use_async']).lower()}",
            f"--output_dir={root / name}",
        ]
    finished = run_concurrently(commands, root, TIMEOUT_S, cwd=root)
    return {name: (returncode, log, root / name) for name, (returncode, log) in finished.items()}


def _check(result, suites: list[str]):
    returncode, log, out = result
    assert returncode == 0, log[-4000:]
    info = json.loads((out / "eval_info.json").read_text())
    assert set(info["per_group"]) == set(suites), info["per_group"].keys()
    for suite in suites:
        group = info["per_group"][suite]
        assert group["n_episodes"] == 2 and "pc_success" in group
        videos = [Path(p) for p in group["video_paths"]]
        assert len(videos) == 2 and all(v.is_file() and v.stat().st_size > 0 for v in videos), videos
        assert all(v.parent == out / "videos" / f"{suite}_0" for v in videos)
    assert 0.0 <= info["overall"]["pc_success"] <= 100.0
    assert "Traceback" not in log, log[-4000:]
    return info


@pytest.mark.parametrize("name", ["robomimic_sync", "robomimic_async"])
def test_lerobot_eval_robomimic(eval_runs, name):
    _check(eval_runs[name], [f"robomimic_{task}" for task in RUNS[name]["tasks"]])


def test_lerobot_eval_of_a_policy_written_by_an_earlier_main(eval_runs):
    _check(eval_runs["written_by_c89249e"], ["robomimic_lift"])


def test_lerobot_eval_pusht(eval_runs):
    info = _check(eval_runs["pusht_async"], ["pusht_dp"])
    # The DP score (max clip(coverage/0.95) over the episode) is LeRobot's max_reward.
    assert all(0.0 <= r <= 1.0 for r in info["per_task"][0]["metrics"]["max_rewards"])
