"""`diffusion_dinov3`: LeRobot's Diffusion Policy with our camera encoders and Diffusion Policy's EMA.

Everything but the encoder is LeRobot's: the FiLM U-Net, the noise schedulers, the loss, the observation
and action queues. Both classes are built by LeRobot's own constructors, so whatever a newer LeRobot sets up
there is inherited; `DiffusionDinov3Model` then puts `make_camera_encoders`' encoders where LeRobot's
`DiffusionModel` puts its ResNet, and `DiffusionDinov3Policy` adds the EMA copy, regime-aware optimizer
groups, and loads a saved policy without contacting the Hub for encoder weights it is about to overwrite.
"""

import copy
from contextlib import contextmanager
from pathlib import Path

import torch
from lerobot.configs import PreTrainedConfig
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.diffusion import modeling_diffusion as md
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE
from torch import Tensor, nn

from lerobot_dinov3.policy.compiled_modules import compile_diffusion_modules
from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
from lerobot_dinov3.policy.ema import EmaCopy
from lerobot_dinov3.policy.feature_cache import FrozenFeatureCache
from lerobot_dinov3.policy.precision import choose_precision, report_precision
from lerobot_dinov3.policy.vision_encoders import make_camera_encoders


class DiffusionDinov3Model(md.DiffusionModel):
    """LeRobot's `DiffusionModel` with `rgb_encoder` built by `make_camera_encoders`, and optionally several
    noise draws per encoded observation in the loss."""

    def __init__(self, config: DiffusionDinov3Config, load_encoder_weights: bool = True):
        """LeRobot's constructor, which has no hook for another encoder, is handed `_unet_view(config)`: the
        camera features already counted in the state vector it conditions on. It so builds the U-Net for
        our encoders' features and no ResNet of its own (one per camera, built only to be discarded). Our
        encoders are built first and registered first, as LeRobot builds and registers its own: seeded
        weights and the parameter order (a resumed optimizer's state is matched to it) stay as they were."""
        encoders = []
        if config.image_features:
            separate = config.use_separate_rgb_encoder_per_camera
            encoders = make_camera_encoders(config, len(config.image_features) if separate else 1, load_encoder_weights)
        super().__init__(_unet_view(config, encoders[0].feature_dim if encoders else 0))
        self.config = config
        if encoders:
            upstream = dict(self._modules)
            self._modules.clear()
            self.rgb_encoder = nn.ModuleList(encoders) if config.use_separate_rgb_encoder_per_camera else encoders[0]
            self._modules.update(upstream)
        self._conditioning_repeats = 1

    def compute_loss(self, batch: dict[str, Tensor]) -> Tensor:
        """LeRobot's loss. With `noise_draws_per_observation = K > 1`, each window's action chunk (and its
        padding mask) is repeated K times, so LeRobot's loss draws K noises and timesteps per window, while
        the observations are encoded once and their conditioning is repeated to match."""
        draws = self.config.noise_draws_per_observation
        if draws == 1:
            return super().compute_loss(batch)
        repeated = dict(batch)
        for key in (ACTION, "action_is_pad"):
            repeated[key] = batch[key].repeat_interleave(draws, dim=0)
        self._conditioning_repeats = draws
        try:
            return super().compute_loss(repeated)
        finally:
            self._conditioning_repeats = 1

    def _prepare_global_conditioning(self, batch: dict[str, Tensor]) -> Tensor:
        conditioning = self._encode_observations(batch)
        if self._conditioning_repeats > 1:
            conditioning = conditioning.repeat_interleave(self._conditioning_repeats, dim=0)
        return conditioning

    def _encode_observations(self, batch: dict[str, Tensor]) -> Tensor:
        """LeRobot's conditioning, except that a frozen backbone's features come from the frame cache when
        training on dataset batches (which carry the frame `index` and the observation padding flags), and
        that with `encoder_gradient_frames=last` only the newest observation step is encoded with autograd."""
        if self.training and self.config.encoder_gradient_frames == "last" and self.config.n_obs_steps > 1:
            return self._encode_with_gradient_through_last_step(batch)
        encoders = self.camera_encoders()
        cached = (
            self.training
            and encoders
            and encoders[0].feature_cache is not None
            and isinstance(self.rgb_encoder, nn.ModuleList)
            and "index" in batch
            and f"{OBS_STATE}_is_pad" in batch
        )
        if not cached:
            return super()._prepare_global_conditioning(batch)
        keys = FrozenFeatureCache.frame_keys(batch["index"], batch[f"{OBS_STATE}_is_pad"])
        images = batch[OBS_IMAGES]  # (B, S, cameras, C, H, W)
        features = [encoder.cached_forward(keys, images[:, :, n]) for n, encoder in enumerate(encoders)]
        conditioning = [batch[OBS_STATE], *features]
        if self.config.env_state_feature:
            conditioning.append(batch[OBS_ENV_STATE])
        return torch.cat(conditioning, dim=-1).flatten(start_dim=1)

    def _encode_with_gradient_through_last_step(self, batch: dict[str, Tensor]) -> Tensor:
        """LeRobot's conditioning computed in two parts, the earlier observation steps without autograd and
        the newest with it, laid out as LeRobot lays them out: (B, steps x features), step-major."""
        keys = [key for key in (OBS_STATE, OBS_IMAGES, OBS_ENV_STATE) if key in batch]
        with torch.no_grad():
            earlier = super()._prepare_global_conditioning({key: batch[key][:, :-1] for key in keys})
        newest = super()._prepare_global_conditioning({key: batch[key][:, -1:] for key in keys})
        return torch.cat([earlier, newest], dim=1)

    def camera_encoders(self) -> list[nn.Module]:
        if not self.config.image_features:
            return []
        return list(self.rgb_encoder) if isinstance(self.rgb_encoder, nn.ModuleList) else [self.rgb_encoder]


class DiffusionDinov3Policy(md.DiffusionPolicy):
    config_class = DiffusionDinov3Config
    name = "diffusion_dinov3"

    def __init__(self, config: DiffusionDinov3Config, load_encoder_weights: bool | None = None, **kwargs):
        """LeRobot's constructor, with its model replaced by ours. It builds that model by name
        (`DiffusionModel(config)`), with no hook for another, so it runs on the meta device: the ResNet-18s
        and U-Net it makes only to be replaced take no memory, no initialisation and no random draws.

        `load_encoder_weights=None` reads pretrained encoder weights only for a new policy: when
        `config.pretrained_path` is set (lerobot-eval, --policy.path, --resume) the checkpoint provides them."""
        with torch.device("meta"):
            super().__init__(config, **kwargs)
        report_precision(choose_precision(config.precision, config.device))
        if load_encoder_weights is None:
            load_encoder_weights = config.pretrained_path is None
        self.diffusion = DiffusionDinov3Model(config, load_encoder_weights=load_encoder_weights)
        self.ema = EmaCopy(self.diffusion, config) if config.use_ema else None
        if config.compile_model:  # the EMA copy too: a deep copy does not carry a module's compiled forward
            compile_diffusion_modules(self.diffusion, config.compile_mode)
            if self.ema is not None:
                compile_diffusion_modules(self.ema.model, config.compile_mode)

    # ---- training ------------------------------------------------------------------------------------

    def get_optim_params(self) -> list[dict]:
        """Trainable parameters only (a frozen encoder is not in the optimizer); in `finetune` the pretrained
        backbone gets its own group at `optimizer_lr * encoder_lr_scale`."""
        backbone_ids = set()
        if self.config.encoder_regime == "finetune":
            for encoder in self.diffusion.camera_encoders():
                backbone_ids.update(id(p) for p in encoder.pretrained_parameters())
        trainable = [p for p in self.diffusion.parameters() if p.requires_grad]
        groups = [{"params": [p for p in trainable if id(p) not in backbone_ids]}]
        backbone = [p for p in trainable if id(p) in backbone_ids]
        if backbone:
            groups.append({"params": backbone, "lr": self.config.optimizer_lr * self.config.encoder_lr_scale})
        return groups

    def update(self) -> None:
        """Called by lerobot-train after every optimizer step: one EMA step."""
        if self.ema is not None:
            self.ema.update(self.diffusion)

    # ---- inference -----------------------------------------------------------------------------------

    @contextmanager
    def _inference_weights(self):
        """In eval mode the EMA copy stands in for the trained model (what Diffusion Policy evaluates)."""
        if self.ema is None or self.training:
            yield
            return
        trained = self._modules["diffusion"]
        self._modules["diffusion"] = self.ema.model
        try:
            yield
        finally:
            self._modules["diffusion"] = trained

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], noise: Tensor | None = None) -> Tensor:
        with self._inference_weights():
            return super().predict_action_chunk(batch, noise=noise)

    # ---- publishing ----------------------------------------------------------------------------------

    def generate_model_card(self, dataset_repo_id, model_type, license, tags, cfg=None, dataset_meta=None):
        """LeRobot's card plus our summary and success table, without the huggingface.co-only validation
        call, so `--policy.push_to_hub=true` works against any Hub-compatible HF_ENDPOINT."""
        from lerobot_dinov3.policy.model_card import build_model_card

        return build_model_card(self.config, dataset_repo_id, license, tags, cfg=cfg, dataset_meta=dataset_meta)

    # ---- loading -------------------------------------------------------------------------------------

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path: str | Path, *, config: PreTrainedConfig | None = None, **kwargs):
        """Load a saved policy; its encoder weights come from the checkpoint, never from `pretrained_encoder`."""
        hub_kwargs = {
            k: kwargs[k]
            for k in (
                "force_download",
                "resume_download",
                "proxies",
                "token",
                "cache_dir",
                "local_files_only",
                "revision",
            )
            if k in kwargs
        }
        if config is None:
            config = PreTrainedConfig.from_pretrained(pretrained_name_or_path, **hub_kwargs)
        if (
            config.is_vit
            and config.encoder_input_size is None
            and "dinov3_crop_fit" not in _saved_config(pretrained_name_or_path, hub_kwargs)
        ):
            # A saved config without `dinov3_crop_fit` belongs to a ViT trained on truncated crops (unless it
            # resized them to `encoder_input_size`, which it did then as now).
            config.dinov3_crop_fit = "truncate"
        kwargs.setdefault("load_encoder_weights", False)
        return super().from_pretrained(pretrained_name_or_path, config=config, **kwargs)


def _unet_view(config: DiffusionDinov3Config, camera_feature_dim: int) -> DiffusionDinov3Config:
    """`config` as LeRobot's `DiffusionModel.__init__` is handed it: no cameras, and the state widened by their
    features, which is how that constructor sizes the U-Net's conditioning (the state, each camera's features
    and the environment state, per observation step); and no `compile_model`, whose `torch.compile` wrapper
    would rename the U-Net's weights (the policy compiles in place). A shallow copy, not validated again."""
    view = copy.copy(config)
    widened = camera_feature_dim * len(config.image_features)
    view.input_features = {
        key: PolicyFeature(ft.type, (ft.shape[0] + widened,))
        if key == OBS_STATE and ft.type is FeatureType.STATE
        else ft
        for key, ft in config.input_features.items()
        if ft.type is not FeatureType.VISUAL
    }
    view.compile_model = False
    return view


def _saved_config(pretrained_name_or_path: str | Path, hub_kwargs: dict) -> dict:
    """The policy's config.json as saved (a directory or a Hub repo; the Hub copy is already cached)."""
    import json

    from huggingface_hub import hf_hub_download
    from huggingface_hub.constants import CONFIG_NAME

    path = Path(pretrained_name_or_path)
    if path.is_dir():
        file = path / CONFIG_NAME
    else:
        file = hf_hub_download(str(pretrained_name_or_path), CONFIG_NAME, **hub_kwargs)
    return json.loads(Path(file).read_text())
