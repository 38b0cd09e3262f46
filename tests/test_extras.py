"""The extras' contract: the policy works with none of them installed, and a command that needs a missing one
says in one line which `pip install` fixes it.

Each check runs in a process of its own in which every module the extras install is made absent
(`sys.modules[name] = None`: importing it raises ModuleNotFoundError and `find_spec` finds nothing, as where it
was never installed), so the suite's own environment, which has them all, stands in for a bare install.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

from conftest import subprocess_env
from lerobot_dinov3.extras import DISTRIBUTION, EXTRAS


def _run_without(modules, code: str, *args: str) -> subprocess.CompletedProcess:
    absent = f"import sys\nfor name in {sorted(set(modules))!r}:\n    sys.modules[name] = None\n"
    return subprocess.run([sys.executable, "-c", absent + code, *args], capture_output=True, text=True,
                          env=subprocess_env(), timeout=600)  # fmt: skip


ALL_OPTIONAL = [name for modules in EXTRAS.values() for name in modules]


def test_the_policy_trains_and_acts_without_any_extra():
    """The plugin, every `lerobot-dinov3` subcommand's module, the env configs, and a policy on one camera of its
    own size: built with its processors, one training step, one action."""
    code = """
import json, torch
import lerobot_policy_dinov3
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.factory import make_pre_post_processors
from lerobot_dinov3.cli import build_parser
from lerobot_dinov3.envs.configs import PushtDPEnvConfig, RobomimicEnvConfig
from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

build_parser()
RobomimicEnvConfig(task="square", action_space="abs"), PushtDPEnvConfig()
config = DiffusionDinov3Config(
    input_features={"observation.images.front": PolicyFeature(FeatureType.VISUAL, (3, 80, 100)),
                    "observation.state": PolicyFeature(FeatureType.STATE, (6,))},
    output_features={"action": PolicyFeature(FeatureType.ACTION, (6,))},
    vision_encoder="resnet18", encoder_regime="scratch", crop_shape=(72, 88), down_dims=(16, 32, 64),
    device="cpu", use_ema=False)
policy = DiffusionDinov3Policy(config)
stats = {key: {"min": torch.zeros(shape), "max": torch.ones(shape), "mean": torch.full(shape, 0.5),
               "std": torch.full(shape, 0.2)}
         for key, shape in (("observation.images.front", (3, 1, 1)), ("observation.state", (6,)), ("action", (6,)))}
pre, post = make_pre_post_processors(config, dataset_stats=stats)
batch = {"observation.images.front": torch.rand(2, 2, 3, 80, 100), "observation.state": torch.randn(2, 2, 6),
         "action": torch.rand(2, 16, 6) * 2 - 1, "action_is_pad": torch.zeros(2, 16, dtype=torch.bool)}
loss, _ = policy.forward(batch)
loss.backward()
policy.eval()
obs = pre({"observation.images.front": torch.rand(1, 3, 80, 100), "observation.state": torch.randn(1, 6)})
action = post(policy.select_action(obs))
loaded = sorted({m.split(".")[0] for m in sys.modules if sys.modules[m] is not None} & set(ABSENT))
print(json.dumps({"loss": float(loss), "action": list(action.shape), "loaded": loaded}))
"""
    out = _run_without(ALL_OPTIONAL, f"ABSENT = {ALL_OPTIONAL!r}\n" + code)
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["action"] == [1, 6] and math.isfinite(result["loss"]) and result["loaded"] == []


def test_a_command_without_its_extra_names_the_install_that_fixes_it(tmp_path):
    """Our commands print the hint as their one-line error (exit 2); LeRobot's lerobot-eval, which builds our
    envs through `make_env`, prints it as its only line (exit 1) instead of a traceback."""
    code = """
import contextlib, io, json
from lerobot_dinov3.cli import main

out, root = {}, sys.argv[1]
for name, argv in {
    "generate": ["generate", "pusht", "--out", f"{root}/demos.zarr", "--num-demos", "1"],
    "convert": ["convert", "robomimic", f"{root}/demos.hdf5", "--root", f"{root}/ds", "--repo-id", "local/x"],
    "report": ["report", root],
    "grid": ["grid", "--out", root],
}.items():
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        out[name] = [main(argv), err.getvalue()]
for name in EXTRAS["sim"] + EXTRAS["study"]:
    sys.modules.pop(name, None)  # installed again: only SLURM's extra is missing now
err = io.StringIO()
with contextlib.redirect_stderr(err):
    out["slurm"] = [main(["grid", "--out", root, "--launcher", "slurm"]), err.getvalue()]
print(json.dumps(out))
"""
    out = _run_without(ALL_OPTIONAL, "from lerobot_dinov3.extras import EXTRAS\n" + code, str(tmp_path))
    assert out.returncode == 0, out.stderr[-3000:]
    said = json.loads(out.stdout.strip().splitlines()[-1])
    for name, extra in (("generate", "sim"), ("convert", "sim"), ("report", "study"), ("grid", "study"),
                        ("slurm", "slurm")):  # fmt: skip
        code, stderr = said[name]
        assert code == 2 and len(stderr.strip().splitlines()) == 1, (name, stderr)
        assert stderr.startswith(f"lerobot-dinov3 {name if name != 'slurm' else 'grid'}: error: "), (name, stderr)
        assert f"pip install '{DISTRIBUTION}[{extra}]'" in stderr, (name, stderr)
    assert "submitit not installed, needed by --launcher slurm" in said["slurm"][1]

    eval_path = "from lerobot.envs.factory import make_env\nfrom lerobot_dinov3.envs import configs\n"
    for env in ("RobomimicEnvConfig()", "PushtDPEnvConfig()"):
        out = _run_without(EXTRAS["sim"], eval_path + f"make_env(configs.{env}, n_envs=1)\n")
        assert out.returncode == 1 and len(out.stderr.strip().splitlines()) == 1, out.stderr[-3000:]
        assert "needed by --env.type=" in out.stderr and f"pip install '{DISTRIBUTION}[sim]'" in out.stderr
