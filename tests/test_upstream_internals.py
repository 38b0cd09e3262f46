"""Every upstream internal the package touches, in one place, each pinned by a test that fails when the
upstream version changes it. Upgrading LeRobot, transformers, robosuite, torch or submitit: run this file
first; a failure names the internal and the module of ours that relies on it.

| upstream internal | used by | why |
|---|---|---|
| LeRobot `DiffusionModel.__init__` skipped (`nn.Module.__init__`), its attributes rebuilt | policy/modeling_diffusion_dinov3.py | LeRobot's constructor builds its own ResNet with no hook for another encoder |
| LeRobot `modeling_diffusion._make_noise_scheduler(name, **kwargs)` | policy/modeling_diffusion_dinov3.py | the same schedulers as the parent, built the parent's way |
| LeRobot `DiffusionModel.compute_loss` calls `self._prepare_global_conditioning(batch)` once and draws noise per row of `batch["action"]` | policy/modeling_diffusion_dinov3.py (`noise_draws_per_observation`) | K draws repeat the actions, not the observations |
| LeRobot `DiffusionPolicy.__init__` skipped (`PreTrainedPolicy.__init__`), `_queues` set by hand | policy/modeling_diffusion_dinov3.py | as above, one level up |
| `nn.Module._modules["diffusion"]` swapped for the EMA copy at inference | policy/modeling_diffusion_dinov3.py | LeRobot's inference path reads `self.diffusion` |
| LeRobot `policies.pretrained._build_card_context(cfg, dataset_meta, input_features, output_features)` | policy/model_card.py | LeRobot's card fields without its huggingface.co-only validation call |
| transformers `PretrainedConfig._attn_implementation` | policy/vision_encoders.py, policy/pretrained_encoders.py | switch the ViT's attention kernel after loading |
| torch `torch.cpu._is_amx_tile_supported`, `_is_avx512_bf16_supported` | policy/precision.py | whether oneDNN has native bf16 |
| torch `torch._inductor.config.freezing` | policy/compiled_modules.py | fold a frozen backbone's weights into its compiled graph |
| robosuite `MjSim._render_context_offscreen`, `MjRenderContext.con` / `_set_mujoco_context_and_buffers()`, `sim.model._model` | sim/render.py | rebuild the GL context without MSAA |
| robosuite `macros.IMAGE_CONVENTION` (global) | sim/robosuite_env.py | robomimic's vertically flipped images |
| robosuite `MujocoEnv._check_success()`, `_get_observations(force_update)`, `sim.data._data` | envs/robomimic_env.py, sim/health.py | success, observations after a state reset, MuJoCo's warning counters |
| submitit `SlurmExecutor._convert_parameters` / `_internal_update_parameters` / `_make_submission_file_text` / `_submitit_command_str` / `affinity` | experiments/grid_jobs.py | print the sbatch script without a cluster (`grid --dry-run`) |
"""

from __future__ import annotations

import inspect


def test_lerobot_diffusion_model_internals():
    from lerobot.policies.diffusion import modeling_diffusion as md

    assert list(inspect.signature(md._make_noise_scheduler).parameters) == ["name", "kwargs"]
    # The attributes DiffusionDinov3Model.__init__ rebuilds are all LeRobot's constructor sets.
    init = inspect.getsource(md.DiffusionModel.__init__)
    for attribute in (
        "self.config",
        "self.rgb_encoder",
        "self.unet",
        "self.noise_scheduler",
        "self.num_inference_steps",
    ):
        assert attribute in init, attribute
    assert init.count("self.") == init.count("self.config") + sum(
        init.count(a) for a in ("self.rgb_encoder", "self.unet", "self.noise_scheduler", "self.num_inference_steps")
    ), "DiffusionModel.__init__ sets an attribute diffusion_dinov3 does not"
    loss = inspect.getsource(md.DiffusionModel.compute_loss)
    assert loss.count("self._prepare_global_conditioning(batch)") == 1
    assert "torch.randn(trajectory.shape" in loss and "size=(trajectory.shape[0],)" in loss
    assert list(inspect.signature(md.DiffusionModel._prepare_global_conditioning).parameters) == ["self", "batch"]


def test_lerobot_diffusion_policy_internals():
    from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy

    init = inspect.getsource(DiffusionPolicy.__init__)
    assert "self._queues = None" in init and "self.diffusion = DiffusionModel(config)" in init
    assert "self.diffusion.generate_actions" in inspect.getsource(DiffusionPolicy.predict_action_chunk)


def test_lerobot_card_context():
    from lerobot.policies.pretrained import _build_card_context

    assert list(inspect.signature(_build_card_context).parameters) == [
        "cfg", "dataset_meta", "input_features", "output_features"]  # fmt: skip


def test_transformers_attention_switch():
    from transformers import DINOv3ViTConfig

    config = DINOv3ViTConfig()
    config._attn_implementation = "eager"
    assert config._attn_implementation == "eager"


def test_torch_cpu_and_inductor_internals():
    import torch
    import torch._inductor.config

    assert callable(torch.cpu._is_amx_tile_supported) and callable(torch.cpu._is_avx512_bf16_supported)
    assert hasattr(torch._inductor.config, "freezing")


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


def test_submitit_script_internals():
    import submitit

    for name in ("_convert_parameters", "_internal_update_parameters", "_make_submission_file_text", "affinity"):
        assert callable(getattr(submitit.SlurmExecutor, name)), name
    assert isinstance(submitit.SlurmExecutor._submitit_command_str, property)
    assert list(inspect.signature(submitit.SlurmExecutor._make_submission_file_text).parameters) == [
        "self", "command", "uid"]  # fmt: skip
