"""Every upstream internal the package touches, in one place, each pinned by a test that fails when the
upstream version changes it. Upgrading LeRobot, transformers, robosuite, gym-pusht, torch or submitit: run this file
first; a failure names the internal and the module of ours that relies on it.

| upstream internal | used by | why |
|---|---|---|
| LeRobot `DiffusionModel.__init__` builds camera encoders only for `image_features`, sizes the U-Net's conditioning from `robot_state_feature`, their `feature_dim` and `env_state_feature`, and wraps the U-Net in `torch.compile` under `compile_model` | policy/modeling_diffusion_dinov3.py (`_unet_view`) | the constructor is handed the config with the cameras' features counted in the state, so it builds our U-Net and no ResNet |
| LeRobot `DiffusionModel.compute_loss` calls `self._prepare_global_conditioning(batch)` once and draws noise per row of `batch["action"]` | policy/modeling_diffusion_dinov3.py (`noise_draws_per_observation`) | K draws repeat the actions, not the observations |
| LeRobot `DiffusionPolicy.__init__` builds its model as `self.diffusion = DiffusionModel(config)` and holds it nowhere else | policy/modeling_diffusion_dinov3.py | the constructor runs on the meta device and its model is replaced by ours |
| `nn.Module._modules["diffusion"]` swapped for the EMA copy at inference | policy/modeling_diffusion_dinov3.py | LeRobot's inference path reads `self.diffusion` |
| LeRobot `policies.pretrained._build_card_context(cfg, dataset_meta, input_features, output_features)` | policy/model_card.py | LeRobot's card fields without its validation call, which only works against the public Hub |
| transformers `PretrainedConfig._attn_implementation` | policy/vision_encoders.py, policy/pretrained_encoders.py | switch the ViT's attention kernel after loading |
| torch `torch.cpu._is_amx_tile_supported`, `_is_avx512_bf16_supported` | policy/precision.py | whether oneDNN has native bf16 |
| torch `torch._inductor.config.freezing` | policy/compiled_modules.py | fold a frozen backbone's weights into its compiled graph |
| robosuite `MjSim._render_context_offscreen`, `MjRenderContext.con` / `_set_mujoco_context_and_buffers()`, `sim.model._model` | sim/render.py | rebuild the GL context without MSAA |
| robosuite `macros.IMAGE_CONVENTION` (global) | sim/robosuite_env.py | robomimic's vertically flipped images |
| robosuite `MujocoEnv._check_success()`, `_get_observations(force_update)`, `sim.data._data` | envs/robomimic_env.py, sim/health.py | success, observations after a state reset, MuJoCo's warning counters |
| robosuite `MjRenderContext.render(width, height, camera_id, segmentation)` replaced per instance; its `gl_ctx`, `scn`, `vopt`, `cam`; an attribute of ours (`_lerobot_dinov3_render_setting`) set on it | sim/render.py | render on the context's own GL context, cull unseen geoms, notice a rebuilt context |
| robosuite `_check_success()` and `_get_observations(force_update)` from the experts too | experts/robosuite_rollout.py | success and observations of the demo being recorded |
| LeRobot `processor.factory.make_default_policy_processor_steps` (its fields) and `make_policy_processor_pipelines`; the normalizer passes complementary data through | policy/processor_diffusion_dinov3.py, policy/normalization.py | LeRobot's diffusion pipelines with two steps of ours around the (un)normalizer |
| LeRobot `DiffusionRgbEncoder.do_crop` (set in `__init__`, read in `forward`) | policy/vision_encoders.py | LeRobot's ResNet encoder built with the crop geometry, its own crop turned off |
| LeRobot's package resource `lerobot.templates/lerobot_modelcard_template.md` | policy/model_card.py | the model card in LeRobot's layout |
| transformers `DINOv3ViTAttention.forward` reads `config._attn_implementation` per call | policy/vision_encoders.py | the kernel switch takes effect after loading |
| torch `torch._inductor.config.patch(freezing=True)` as a context manager | policy/compiled_modules.py | freezing only around a frozen backbone's calls |
| gym-pusht `PushTEnv._setup()`, `_get_coverage()`, `_get_info()["n_contacts"]`, `_block_shapes`, `get_keypoints`, `dt`, `control_hz`, `k_p`, `k_v` | envs/pusht_env.py, experts/pusht_expert.py, experts/pusht_rollout.py | coverage, the zarr's keypoints and contacts, a private pymunk world with the env's own physics |
| stdlib `multiprocessing.spawn` prepares a child from `sys.modules["__main__"]` | experts/parallel.py | workers start without re-importing the parent's main script |
| LeRobot's video encoding (`encode_video_frames`, SVT-AV1 by default) leaves the thread that encoded at SCHED_FIFO when run as root | datasets/writer.py (`scheduling_policy_kept`) | the converter gives its thread back its policy, or every process it starts afterwards inherits real-time priority |
| submitit `SlurmExecutor._convert_parameters` / `_internal_update_parameters` / `_make_submission_file_text` / `_submitit_command_str` / `affinity` | grid/jobs.py | print the sbatch script without a cluster (`grid --dry-run`) |
"""

from __future__ import annotations

import inspect
import os
import subprocess
import sys

import pytest


def test_lerobot_diffusion_model_internals():
    """Where our encoder has LeRobot's feature size (ResNet-18, SpatialSoftmax head, GroupNorm), LeRobot's
    constructor given the real config and ours given the view build the same model around the encoders."""
    import torch
    from lerobot.policies.diffusion import modeling_diffusion as md

    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Model
    from policy_helpers import make_config

    config = make_config(vision_encoder="resnet18", encoder_regime="scratch", resnet_pooling="spatial_softmax")
    with torch.device("meta"):
        theirs = md.DiffusionModel(config)
    ours = DiffusionDinov3Model(config)
    assert list(dict(theirs.named_children())) == list(dict(ours.named_children())) == ["rgb_encoder", "unet"]
    assert {k: v.shape for k, v in theirs.unet.state_dict().items()} == {
        k: v.shape for k, v in ours.unet.state_dict().items()
    }
    assert theirs.num_inference_steps == ours.num_inference_steps
    assert dict(theirs.noise_scheduler.config) == dict(ours.noise_scheduler.config)
    loss = inspect.getsource(md.DiffusionModel.compute_loss)
    assert loss.count("self._prepare_global_conditioning(batch)") == 1
    assert "torch.randn(trajectory.shape" in loss and "size=(trajectory.shape[0],)" in loss
    assert list(inspect.signature(md.DiffusionModel._prepare_global_conditioning).parameters) == ["self", "batch"]


def test_lerobot_diffusion_policy_internals():
    import torch
    from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy

    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Model, DiffusionDinov3Policy
    from policy_helpers import make_config

    assert "self.diffusion = DiffusionModel(config)" in inspect.getsource(DiffusionPolicy.__init__)
    assert "self.diffusion.generate_actions" in inspect.getsource(DiffusionPolicy.predict_action_chunk)
    policy = DiffusionDinov3Policy(make_config(vision_encoder="resnet18", encoder_regime="scratch", use_ema=False))
    assert type(policy.diffusion) is DiffusionDinov3Model
    meta = [
        name for name, t in [*policy.named_parameters(), *policy.named_buffers()] if t.device == torch.device("meta")
    ]
    assert not meta, f"left on the meta device by DiffusionPolicy.__init__: {meta}"


def test_lerobot_card_context():
    from lerobot.policies.pretrained import _build_card_context

    assert list(inspect.signature(_build_card_context).parameters) == [
        "cfg", "dataset_meta", "input_features", "output_features"]  # fmt: skip


def test_transformers_attention_switch():
    from transformers import DINOv3ViTConfig
    from transformers.models.dinov3_vit import modeling_dinov3_vit

    config = DINOv3ViTConfig()
    config._attn_implementation = "eager"
    assert config._attn_implementation == "eager"
    # read at call time, so a switch after loading reaches every layer
    assert "_attn_implementation" in inspect.getsource(modeling_dinov3_vit.DINOv3ViTAttention.forward)


def test_ema_swap_through_modules():
    """`self._modules["diffusion"] = ema` is what `self.diffusion` then returns (nn.Module's attribute lookup)."""
    import torch

    holder, ema = torch.nn.Module(), torch.nn.Linear(1, 1)
    holder.diffusion = torch.nn.Linear(1, 1)
    holder._modules["diffusion"] = ema
    assert holder.diffusion is ema and dict(holder.named_children()) == {"diffusion": ema}


def test_lerobot_default_processor_steps():
    import dataclasses

    from lerobot.processor import NormalizerProcessorStep, TransitionKey
    from lerobot.processor.converters import create_transition
    from lerobot.processor.factory import DefaultPolicyProcessorSteps, make_policy_processor_pipelines

    fields = [f.name for f in dataclasses.fields(DefaultPolicyProcessorSteps)]
    assert fields == ["rename_observations", "add_batch_dim", "to_device", "normalize", "unnormalize", "to_cpu"]
    assert list(inspect.signature(make_policy_processor_pipelines).parameters) == ["input_steps", "output_steps"]
    transition = create_transition(complementary_data={"kept": 1})
    assert NormalizerProcessorStep(features={}, norm_map={})(transition)[TransitionKey.COMPLEMENTARY_DATA] == {
        "kept": 1
    }


def test_lerobot_rgb_encoder_crop_switch_and_card_template():
    from importlib.resources import files

    from lerobot.policies.diffusion.modeling_diffusion import DiffusionRgbEncoder

    assert "self.do_crop" in inspect.getsource(DiffusionRgbEncoder.__init__)
    assert "if self.do_crop" in inspect.getsource(DiffusionRgbEncoder.forward)
    assert files("lerobot.templates").joinpath("lerobot_modelcard_template.md").is_file()


def test_torch_cpu_and_inductor_internals():
    import torch
    import torch._inductor.config

    assert callable(torch.cpu._is_amx_tile_supported) and callable(torch.cpu._is_avx512_bf16_supported)
    assert hasattr(torch._inductor.config, "freezing")
    before = torch._inductor.config.freezing
    with torch._inductor.config.patch(freezing=not before):
        assert torch._inductor.config.freezing is (not before)
    assert torch._inductor.config.freezing is before


def test_robosuite_internals():
    import robosuite.macros as macros
    from robosuite.environments.base import MujocoEnv
    from robosuite.utils.binding_utils import MjData, MjModel, MjRenderContext, MjSim

    assert macros.IMAGE_CONVENTION in ("opengl", "opencv")
    assert callable(MjRenderContext._set_mujoco_context_and_buffers)
    init = inspect.getsource(MjRenderContext.__init__) + inspect.getsource(
        MjRenderContext._set_mujoco_context_and_buffers
    )
    assert "self.con = mujoco.MjrContext" in init
    assert "_render_context_offscreen" in inspect.getsource(MjSim)
    assert "self._model = model_ptr" in inspect.getsource(MjModel.__init__)
    assert "self._data = mujoco.MjData(" in inspect.getsource(MjData.__init__)
    assert callable(MujocoEnv._check_success)
    assert "force_update" in inspect.signature(MujocoEnv._get_observations).parameters
    assert list(inspect.signature(MjRenderContext.render).parameters) == [
        "self", "width", "height", "camera_id", "segmentation"]  # fmt: skip
    context = inspect.getsource(MjRenderContext)
    for attribute in ("self.gl_ctx", "self.scn", "self.vopt", "self.cam"):
        assert attribute in context, attribute
    assert "__slots__" not in context  # our marker attribute can be set on it


def test_gym_pusht_internals():
    from gym_pusht.envs.pusht import PushTEnv

    source = inspect.getsource(PushTEnv)
    for name in ("def _setup(self)", "def _get_coverage(self)", "def _get_info(self)", "def get_keypoints"):
        assert name in source, name
    assert '"n_contacts"' in inspect.getsource(PushTEnv._get_info)
    for attribute in ("self._block_shapes", "self.dt", "self.control_hz", "self.k_p", "self.k_v"):
        assert attribute in source, attribute


def test_spawn_prepares_children_from_the_main_module():
    import multiprocessing.spawn

    assert "sys.modules['__main__']" in inspect.getsource(multiprocessing.spawn.get_preparation_data)


def test_submitit_script_internals():
    import submitit

    for name in ("_convert_parameters", "_internal_update_parameters", "_make_submission_file_text", "affinity"):
        assert callable(getattr(submitit.SlurmExecutor, name)), name
    assert isinstance(submitit.SlurmExecutor._submitit_command_str, property)
    assert list(inspect.signature(submitit.SlurmExecutor._make_submission_file_text).parameters) == [
        "self", "command", "uid"]  # fmt: skip


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() != 0,
    reason="only root may take real-time priority: the encoder leaves a non-root thread's policy alone",
)
def test_lerobot_video_encoding_raises_the_thread_to_real_time(tmp_path):
    """In a process of its own, so that this one keeps its policy."""
    code = (
        "import os, sys, pathlib, numpy as np, PIL.Image; from lerobot.datasets.video_utils import encode_video_frames; "
        "d = pathlib.Path(sys.argv[1]); "
        "[PIL.Image.fromarray(np.full((32, 32, 3), 40 * i, np.uint8)).save(d / f'frame-{i:06d}.png') for i in range(3)]; "
        "before = os.sched_getscheduler(0); encode_video_frames(d, d / 'out.mp4', fps=10); "
        "print(before, os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)"
    )
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split()[-3:] == [str(os.SCHED_OTHER), str(os.SCHED_FIFO), "99"], out.stdout
