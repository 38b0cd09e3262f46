"""A dataset and a policy written by `main` before the layout moves of issue 16 (commit c89249e) still load
and run: the converter's dataset (LeRobot v3 files plus the package's own meta: conversion record, initial
states, env args) and a `lerobot-train` checkpoint of a finetuned-DINOv3 policy whose pretrained-encoder
directory no longer exists (its weights are in the checkpoint). `make.sh` beside the files wrote them;
`test_envs_lerobot_eval.py` evaluates the policy from the dataset's initial states with `lerobot-eval`.
"""

from __future__ import annotations

import json
from pathlib import Path

FIXTURES = Path(__file__).parent / "data" / "written_by_c89249e"
DATASET, POLICY = FIXTURES / "lift_1demo", FIXTURES / "policy"


def test_the_dataset_loads_and_plans():
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_dinov3.envs.init_states import load_init_states
    from lerobot_dinov3.grid.plan import inspect_dataset

    info = inspect_dataset("lift", DATASET, need_init_states=True)
    assert (info.action_mode, info.episodes, info.init_states) == ("abs", 1, 1)
    dataset = LeRobotDataset("local/lift_1demo", root=DATASET)
    frame = dataset[len(dataset) - 1]
    assert frame["action"].shape == (10,) and frame["observation.state"].shape == (9,)
    assert frame["observation.images.agentview"].shape == (3, 84, 84)
    _, states = load_init_states(DATASET)
    assert len(states) == 1 and states[0].ndim == 1
    assert json.loads((DATASET / "meta" / "conversion.json").read_text())["action_space"] == "abs"


def test_the_policy_loads_and_acts_on_the_datasets_frames(monkeypatch):
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_dinov3.policy import vision_encoders
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    def never(source):
        raise AssertionError(f"loading a checkpoint read its pretrained encoder again: {source}")

    monkeypatch.setattr(vision_encoders, "load_dinov3", never)  # the weights are in the checkpoint
    policy = DiffusionDinov3Policy.from_pretrained(POLICY)
    policy.eval()
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(POLICY))
    frame = LeRobotDataset("local/lift_1demo", root=DATASET)[0]
    obs = {k: v.unsqueeze(0) for k, v in frame.items() if k.startswith("observation.")}
    with torch.no_grad():
        action = post(policy.select_action(pre(obs)))
    assert action.shape == (1, 10) and torch.isfinite(action).all()


def test_the_policy_passes_the_checkpoint_check():
    """Its EMA copy shares the frozen mask tokens with the model, so the file holds them once: the check that
    guards pushes and resumes must count a shared tensor once (it once called every DINOv3 checkpoint
    damaged, and the grid deleted them)."""
    from lerobot_dinov3.hub.checkpoint_check import verify_pretrained_model

    verify_pretrained_model(POLICY)
