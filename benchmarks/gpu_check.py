"""The policy's GPU check in one command (issue 42): its CUDA tests, its speed against LeRobot's built-in
`diffusion`, and the finetune step's FLOP efficiency, written to one results file.

In about 8 minutes on an H100 (`--budget-s`, default 480: a case that no longer fits is written as skipped) it
1. runs `pytest -m cuda tests/test_cuda.py` and records the pass / fail counts and each failure's first line;
2. times the warm training step (the median of `--steps` after `--warmup`, torch.cuda.synchronize around each)
   of ResNet-18 scratch, DINOv3-S scratch, finetune and frozen (feature cache on and off) at the study's
   batch 32, and of DINOv3-S finetune at batch 64, in fp32 and bf16, beside the built-in `diffusion`
   (ResNet-18 scratch) at identical settings (benchmarks/_common.py);
3. times the DDIM-10 and DDPM-100 action chunk at batch 1 (`predict_action_chunk`, as inference.py does);
4. counts the batch-64 bf16 finetune step's FLOPs with FlopCounterMode and sets its TFLOP/s against the GPU's
   dense bf16 peak, with a profile of its top kernels when that is below 40% (or the peak is unknown);
then writes the ratios and the issue's targets, each met or not met.

A step is what lerobot-train does: forward (under bf16 autocast for the bf16 lines), backward, grad-norm clip,
AdamW step, zero_grad and the policy's `update()`. The fp32 lines run fp32 as lerobot-train does on CUDA: TF32
matmuls and convolutions, cuDNN autotuning on. Cases run one after the other, each freed before the next: a
GPU does not drift the way the shared CPU VMs do that the other benchmarks interleave their rounds for.

    python3 benchmarks/gpu_check.py [--out FILE] [--steps 10] [--budget-s 480] [--skip-tests]
    .venv/bin/python benchmarks/gpu_check.py --cpu --out /tmp/gpu_check.txt

`--cpu` is the dry run tests/test_gpu_check.py makes: every path on the CPU, on one thread, with tiny models
(ViT-S shrunk to 3 layers of width 32, a 2-level U-Net, 44 px crops), batch 2, 2 timed steps, 1 timed chunk,
no time budget and no CUDA tests; its figures say nothing about a GPU. benchmarks/prepare_gpu_wheels.sh
prepares a GPU machine that lacks LeRobot.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import datetime
import gc
import importlib.metadata
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from unittest import mock

import torch
from tqdm import tqdm

from _common import batch, builtin_policy, observation, our_policy, save_random_pretrained
from lerobot_dinov3.errors import UserError

REPO = Path(__file__).resolve().parents[1]
CUDA_TESTS = "tests/test_cuda.py"

# Dense bf16 tensor-core peaks from NVIDIA's datasheets (half their "with sparsity" figures), by the first
# name fragment found in torch.cuda.get_device_name(); other GPUs report "peak unknown".
BF16_DENSE_PEAK_TFLOPS = (
    ("H200", 989.0, "H200"),
    ("H100 PCIe", 756.0, "H100 PCIe"),
    ("H100 NVL", 835.0, "H100 NVL"),
    ("H100", 989.0, "H100 SXM"),
    ("A100", 312.0, "A100"),
)

# The targets.
MAX_OVERHEAD = 1.05  # our ResNet-18 scratch step / the built-in's
MAX_DDIM10_MS = 15.0  # DINOv3-S DDIM-10 chunk at batch 1
MIN_PEAK_SHARE = 0.40  # DINOv3-S finetune bf16 batch 64, of the dense bf16 peak

# The dry run's ViT-S: the shipped geometry with these fields shrunk, so that scratch is tiny too.
TINY_VIT = {"hidden_size": 32, "intermediate_size": 64, "num_hidden_layers": 3, "num_attention_heads": 2}

LABEL_WIDTH, RATIO_WIDTH = 44, 84


@dataclass(frozen=True)
class Sizes:
    batch: int  # the study's
    flops_batch: int  # the FLOP-efficiency line's
    warmup: int
    steps: int
    latency_warmup: int
    repeats: int
    profiled_steps: int
    policy: dict = field(default_factory=dict)  # settings both policies change (the dry run's tiny U-Net)


GPU_SIZES = Sizes(batch=32, flops_batch=64, warmup=3, steps=10, latency_warmup=2, repeats=10, profiled_steps=3)
CPU_SIZES = Sizes(batch=2, flops_batch=4, warmup=1, steps=2, latency_warmup=0, repeats=1, profiled_steps=1,
                  policy={"down_dims": (16, 32), "diffusion_step_embed_dim": 16, "crop_shape": (44, 44)})  # fmt: skip


class Budget:
    """Wall-clock seconds left of the run's budget, counted from the script's start."""

    def __init__(self, seconds: float):
        self.end = time.monotonic() + seconds

    def left(self) -> float:
        return self.end - time.monotonic()


class Report:
    """The results file: named sections of lines, rewritten with every line, so that a run cut short (a
    machine's time limit) still leaves all it measured."""

    def __init__(self, path: Path):
        self.path = path
        self.sections: dict[str, list[str]] = {}

    def add(self, section: str, line: str) -> None:
        self.sections.setdefault(section, []).append(line)
        self.write()

    def write(self) -> None:
        text = "\n".join(f"[{name}]\n" + "\n".join(lines) + "\n" for name, lines in self.sections.items())
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(text)
        tmp.replace(self.path)


def synchronize(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def bf16_works(device: torch.device) -> tuple[bool, str]:
    """Whether the bf16 lines run here: a GPU without native bf16 skips them; the dry run attempts them on any
    CPU (tiny models, so emulated bf16 costs seconds, not minutes)."""
    if device.type == "cuda" and not torch.cuda.is_bf16_supported(including_emulation=False):
        return False, f"{torch.cuda.get_device_name(device)} has no native bf16"
    return True, ""


def first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0] if text else ''}"[:300]


def free(device: torch.device) -> None:
    gc.collect()
    if device.type == "cuda":
        torch.cuda.empty_cache()


# ---------------------------------------------------------------------------------------------- machine


def gpu_driver() -> str:
    try:
        out = subprocess.run(["nvidia-smi", "--query-gpu=driver_version", "--format=csv,noheader"],
                             capture_output=True, text=True, timeout=30, check=True).stdout.strip()  # fmt: skip
        return f"{out.splitlines()[0]} (nvidia-smi)"
    except (OSError, subprocess.SubprocessError, IndexError):
        return f"unknown (nvidia-smi unavailable; torch built for CUDA {torch.version.cuda})"


def bf16_peak(device: torch.device) -> tuple[float, str] | None:
    if device.type != "cuda":
        return None
    name = torch.cuda.get_device_name(device)
    for fragment, tflops, label in BF16_DENSE_PEAK_TFLOPS:
        if fragment in name:
            return tflops, label
    return None


def version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def machine_section(report: Report, device: torch.device, sizes: Sizes, budget_s: float) -> None:
    from lerobot_dinov3.grid.provenance import describe_machine
    from lerobot_dinov3.policy.precision import choose_precision

    def add(line: str) -> None:
        report.add("machine", line)

    if device.type == "cuda":
        props = torch.cuda.get_device_properties(device)
        add("mode: gpu")
        add(f"gpu: {props.name}, {props.total_memory / 2**30:.1f} GiB, {props.multi_processor_count} SMs")
        add(f"driver: {gpu_driver()}")
        add("fp32 lines: TF32 matmuls and convolutions, cudnn.benchmark on (as lerobot-train runs fp32 on CUDA)")
    else:
        add("mode: cpu dry run (tiny models and batches: its figures say nothing about a GPU)")
        add("gpu: none (--cpu)")
        add("driver: none (--cpu)")
        add("fp32 lines: plain fp32")
    cudnn = torch.backends.cudnn.version() if torch.backends.cudnn.is_available() else None
    add(f"torch: {torch.__version__}, CUDA {torch.version.cuda}, cuDNN {cudnn}")
    add(f"packages: transformers {version('transformers')}, lerobot {version('lerobot')}, "
        f"lerobot_policy_dinov3 {version('lerobot_policy_dinov3')}, accelerate {version('accelerate')}, "
        f"python {platform.python_version()}")  # fmt: skip
    add(f"cpu: {describe_machine()}")
    choice = choose_precision("auto", str(device))
    add(f"precision=auto here: {'bf16' if choice.use_amp else 'fp32'} ({choice.reason}; {choice.hardware})")
    peak = bf16_peak(device)
    add(f"bf16 dense peak: {f'{peak[0]:.0f} TFLOP/s ({peak[1]}, NVIDIA datasheet)' if peak else 'peak unknown'}")
    add(f"sizes: batch {sizes.batch} (FLOP line batch {sizes.flops_batch}), {sizes.warmup} warm-up + "
        f"{sizes.steps} timed steps per case; chunk latency {sizes.latency_warmup} warm-up + {sizes.repeats} "
        f"timed chunks; budget {'none' if budget_s == float('inf') else f'{budget_s:.0f} s'}")  # fmt: skip
    add(f"date: {datetime.datetime.now(datetime.UTC).strftime('%Y-%m-%d %H:%M UTC')}")
    add(f"command: {' '.join([Path(sys.argv[0]).name, *sys.argv[1:]])}")


# ------------------------------------------------------------------------------------------------ tests


def cuda_tests(report: Report, cpu: bool, skip: bool, timeout: float) -> None:
    """`pytest -m cuda tests/test_cuda.py` in its own process, counted from its JUnit XML."""
    command = f"pytest -m cuda {CUDA_TESTS}"
    if cpu:
        report.add("cuda tests", f"{command}: skipped: --cpu dry run, the CUDA tests need a GPU "
                                  "(LEROBOT_DINOV3_CUDA_TESTS_DEVICE=cpu runs their checks on the CPU)")  # fmt: skip
        return
    if skip:
        report.add("cuda tests", f"{command}: skipped: --skip-tests")
        return
    if timeout < 30:
        report.add("cuda tests", f"{command}: skipped: out of the time budget (--budget-s)")
        return
    with tempfile.TemporaryDirectory() as tmp:
        xml, log = Path(tmp) / "junit.xml", Path(tmp) / "pytest.log"
        args = [sys.executable, "-m", "pytest", "-m", "cuda", CUDA_TESTS, "-q", "-p", "no:cacheprovider",
                f"--junitxml={xml}"]  # fmt: skip
        start = time.monotonic()
        with open(log, "w") as out:
            proc = subprocess.Popen(args, cwd=REPO, stdout=out, stderr=subprocess.STDOUT,
                                    env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
            try:
                code = proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                code = None
        elapsed = time.monotonic() - start
        tail = log.read_text(errors="replace").splitlines()[-25:]
        if not xml.exists():
            why = f"timed out after {timeout:.0f} s" if code is None else f"exit code {code}, no JUnit XML"
            report.add("cuda tests", f"{command}: failed: {why}")
            report.add("cuda tests", "last lines of its output:")
            for line in tail:
                report.add("cuda tests", f"  | {line}")
            return
        counts, problems = junit_counts(xml)
        report.add("cuda tests", f"{command}: {counts['passed']} passed, {counts['failed']} failed, "
                                 f"{counts['errors']} errors, {counts['skipped']} skipped in {elapsed:.0f} s"
                                 + (f" (timed out after {timeout:.0f} s)" if code is None else ""))  # fmt: skip
        for problem in problems:
            report.add("cuda tests", f"  {problem}")
        if counts["failed"] or counts["errors"]:
            report.add("cuda tests", "last lines of its output:")
            for line in tail:
                report.add("cuda tests", f"  | {line}")


def junit_counts(xml: Path) -> tuple[dict[str, int], list[str]]:
    """(passed, failed, errors, skipped) and one line per test that did not pass."""
    counts = {"passed": 0, "failed": 0, "errors": 0, "skipped": 0}
    problems = []
    for case in ET.parse(xml).getroot().iter("testcase"):
        outcome = "passed"
        for child in case:
            if child.tag in ("failure", "error", "skipped"):
                outcome = {"failure": "failed", "error": "errors", "skipped": "skipped"}[child.tag]
                message = (child.get("message") or child.text or "").strip().splitlines()
                problems.append(f"{outcome.rstrip('s')}: {case.get('name')}: {message[0][:240] if message else ''}")
                break
        counts[outcome] += 1
    return counts, problems


# ---------------------------------------------------------------------------------------- training step


class TrainCase:
    """One policy and its AdamW (the same optimizer for ours and the built-in), stepped as lerobot-train does."""

    def __init__(self, policy, device: torch.device, bf16: bool):
        self.policy, self.device, self.bf16 = policy, device, bf16
        self.policy.train()
        self.optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=1e-4, weight_decay=1e-6)

    def step(self, data: dict[str, torch.Tensor]) -> float:
        synchronize(self.device)
        start = time.perf_counter()
        self.policy.train()
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            loss, _ = self.policy.forward(data)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.policy.parameters(), 10.0)
        self.optimizer.step()
        self.optimizer.zero_grad()
        if hasattr(self.policy, "update"):
            self.policy.update()
        synchronize(self.device)
        elapsed = time.perf_counter() - start
        if not torch.isfinite(loss):
            raise FloatingPointError(f"loss {loss.item()}")
        return elapsed


BUILTIN = "builtin diffusion resnet18 scratch"
OURS_RESNET = "ours resnet18 scratch"
SCRATCH, FINETUNE = "ours dinov3_vits16 scratch", "ours dinov3_vits16 finetune"
FROZEN, FROZEN_NO_CACHE = "ours dinov3_vits16 frozen (feature cache)", "ours dinov3_vits16 frozen, no cache"


def train_cases(sizes: Sizes, pretrained: dict[str, Path]) -> list[tuple[str, int, object]]:
    """(label, batch, make(device)) of every training-step case, the study's batch first."""
    o = sizes.policy
    study = [
        (BUILTIN, lambda d: builtin_policy(d, **o)),
        (OURS_RESNET, lambda d: our_policy("resnet18", "scratch", device=d, **o)),
        (SCRATCH, lambda d: our_policy("dinov3_vits16", "scratch", device=d, **o)),
        (FINETUNE, lambda d: our_policy("dinov3_vits16", "finetune", pretrained, device=d, **o)),
        (FROZEN, lambda d: our_policy("dinov3_vits16", "frozen", pretrained, device=d, **o)),
        (FROZEN_NO_CACHE,
         lambda d: our_policy("dinov3_vits16", "frozen", pretrained, device=d, frozen_feature_cache=False, **o)),
    ]  # fmt: skip
    cases = [(label, sizes.batch, make) for label, make in study]
    cases.append((FINETUNE, sizes.flops_batch, study[3][1]))
    return cases


def step_line(label: str, size: int, tag: str, result: str) -> str:
    return f"  {label:<{LABEL_WIDTH}s} batch {size:<3d} {tag}  {result}"


def training_step(report: Report, device: torch.device, sizes: Sizes, pretrained: dict[str, Path],
                  budget: Budget, reserve_s: float) -> tuple[dict, TrainCase | None]:  # fmt: skip
    """Median step seconds per (label, batch, precision); also returns the FLOP line's case, still alive."""
    section = "training step"
    report.add(section, f"  median ms per step of {sizes.steps} after {sizes.warmup} warm-up steps "
                        "(min, max), synchronized around each step")  # fmt: skip
    bf16_ok, bf16_why = bf16_works(device)
    medians: dict[tuple[str, int, str], float] = {}
    kept = None
    runs = [
        (label, size, make, tag) for label, size, make in train_cases(sizes, pretrained) for tag in ("fp32", "bf16")
    ]
    for label, size, make, tag in tqdm(runs, desc="training step", unit="case", leave=False):
        if tag == "bf16" and not bf16_ok:
            report.add(section, step_line(label, size, tag, f"skipped: {bf16_why}"))
            continue
        if budget.left() < reserve_s:
            report.add(section, step_line(label, size, tag, "skipped: out of the time budget (--budget-s)"))
            continue
        case = None
        try:
            torch.manual_seed(0)
            case = TrainCase(make(device), device, bf16=tag == "bf16")
            data = batch(size, device=device)
            for _ in range(sizes.warmup):
                case.step(data)
            times = [case.step(data) for _ in range(sizes.steps)]
            medians[(label, size, tag)] = statistics.median(times)
            result = (
                f"{medians[(label, size, tag)] * 1e3:9.2f} ms  (min {min(times) * 1e3:.2f}, max {max(times) * 1e3:.2f})"
            )
            report.add(section, step_line(label, size, tag, result))
            if (label, size, tag) == (FINETUNE, sizes.flops_batch, "bf16" if bf16_ok else "fp32"):
                kept = case  # the FLOP line's case: counted and profiled later
        except Exception as err:  # noqa: BLE001  (one broken case must not lose the others)
            traceback.print_exc()
            report.add(section, step_line(label, size, tag, f"failed: {first_line(err)}"))
        finally:
            if case is not kept:
                del case
            free(device)
    return medians, kept


# ------------------------------------------------------------------------------------------ chunk latency


def latency_cases(sizes: Sizes) -> list[tuple[str, str, object]]:
    """(label, scheduler, make(device)) of every latency case."""
    o = sizes.policy
    schedulers = {"DDIM-10": {"noise_scheduler_type": "DDIM", "num_inference_steps": 10},
                  "DDPM-100": {"noise_scheduler_type": "DDPM", "num_inference_steps": 100}}  # fmt: skip
    cases = []
    for name, s in schedulers.items():
        cases += [
            ("builtin diffusion resnet18", name, lambda d, s=s: builtin_policy(d, **o, **s)),
            ("ours resnet18", name, lambda d, s=s: our_policy("resnet18", "scratch", device=d, **o, **s)),
            ("ours dinov3_vits16", name, lambda d, s=s: our_policy("dinov3_vits16", "scratch", device=d, **o, **s)),
        ]
    return cases


def chunk_seconds(policy, obs: dict[str, torch.Tensor], device: torch.device, bf16: bool) -> float:
    policy.reset()
    synchronize(device)
    start = time.perf_counter()
    with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
        actions = policy.predict_action_chunk(obs)
    synchronize(device)
    elapsed = time.perf_counter() - start
    if actions.shape != (1, 8, 10) or not torch.isfinite(actions).all():
        raise ValueError(f"bad action chunk: shape {tuple(actions.shape)}")
    return elapsed


def chunk_latency(report: Report, device: torch.device, sizes: Sizes, budget: Budget,
                  reserve_s: float) -> dict:  # fmt: skip
    """Median ms per 8-action chunk at batch 1 per (label, scheduler, precision)."""
    section = "chunk latency"
    report.add(section, f"  median ms per 8-action chunk at batch 1 (predict_action_chunk) of {sizes.repeats} "
                        f"after {sizes.latency_warmup} warm-up chunks (min, max)")  # fmt: skip
    bf16_ok, bf16_why = bf16_works(device)
    medians: dict[tuple[str, str, str], float] = {}
    obs = observation(device)
    for label, scheduler, make in tqdm(latency_cases(sizes), desc="chunk latency", unit="case", leave=False):
        name = f"{label} {scheduler}"
        policy = None
        for tag in ("fp32", "bf16"):

            def line(result: str, name: str = name, tag: str = tag) -> None:
                report.add(section, f"  {name:<{LABEL_WIDTH}s} batch 1   {tag}  {result}")

            if tag == "bf16" and not bf16_ok:
                line(f"skipped: {bf16_why}")
                continue
            if budget.left() < reserve_s:
                line("skipped: out of the time budget (--budget-s)")
                continue
            try:
                if policy is None:
                    torch.manual_seed(0)
                    policy = make(device).eval()
                with torch.inference_mode():
                    for _ in range(sizes.latency_warmup):
                        chunk_seconds(policy, obs, device, tag == "bf16")
                    times = [chunk_seconds(policy, obs, device, tag == "bf16") for _ in range(sizes.repeats)]
                medians[(label, scheduler, tag)] = statistics.median(times) * 1e3
                line(f"{medians[(label, scheduler, tag)]:9.2f} ms  (min {min(times) * 1e3:.2f}, "
                     f"max {max(times) * 1e3:.2f})")  # fmt: skip
            except Exception as err:  # noqa: BLE001
                traceback.print_exc()
                line(f"failed: {first_line(err)}")
        del policy
        free(device)
    return medians


# ------------------------------------------------------------------------------------------------ FLOPs


def flops(report: Report, device: torch.device, sizes: Sizes, case: TrainCase | None, medians: dict) -> float | None:
    """TFLOP/s of the batch-64 finetune step; returns its share of the bf16 peak (None: not judged)."""
    from torch.utils.flop_counter import FlopCounterMode

    section = "flops"
    size = sizes.flops_batch
    if case is None:
        report.add(section, step_line(FINETUNE, size, "bf16", "skipped: its training-step case did not run"))
        return None
    data = batch(size, device=device)
    counter = FlopCounterMode(display=False)
    with counter:
        case.step(data)
    total = counter.get_total_flops()
    peak = bf16_peak(device)
    share = None
    for tag in ("fp32", "bf16"):
        seconds = medians.get((FINETUNE, size, tag))
        if seconds is None:
            report.add(section, step_line(FINETUNE, size, tag, "skipped: no step time"))
            continue
        achieved = total / seconds / 1e12
        line = (f"{total / 1e12:.4g} TFLOP per step (forward + backward, FlopCounterMode) / "
                f"{seconds * 1e3:.2f} ms = {achieved:.4g} TFLOP/s")  # fmt: skip
        if tag == "bf16" and peak:
            share = achieved / peak[0]
            line += f" = {share:.1%} of the {peak[0]:.0f} TFLOP/s dense bf16 peak ({peak[1]})"
        elif tag == "bf16":
            line += " (peak unknown)"
        else:
            line += " (not set against a peak: fp32 runs as TF32)" if device.type == "cuda" else ""
        report.add(section, step_line(FINETUNE, size, tag, line))
    if share is None or share < MIN_PEAK_SHARE:
        profile(report, device, sizes, case, data, share)
    return share


def profile(report: Report, device: torch.device, sizes: Sizes, case: TrainCase, data, share: float | None) -> None:
    """The step's top kernels (operators on the CPU) by their own time, for when it is far from the peak."""
    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as profiler

    cuda = device.type == "cuda"
    activities = [ProfilerActivity.CPU, *([ProfilerActivity.CUDA] if cuda else [])]
    with profiler(activities=activities, acc_events=True) as prof:
        for _ in range(sizes.profiled_steps):
            case.step(data)
    why = "peak unknown" if share is None else f"{share:.1%} of the peak, below {MIN_PEAK_SHARE:.0%}"
    tag = "bf16" if case.bf16 else "fp32"
    report.add("profile", f"  {FINETUNE}, batch {sizes.flops_batch}, {tag}, {sizes.profiled_steps} steps ({why}); "
                          f"top 15 by self {'device' if cuda else 'CPU'} time")  # fmt: skip
    table = prof.key_averages().table(sort_by="self_device_time_total" if cuda else "self_cpu_time_total",
                                      row_limit=15, max_name_column_width=60)  # fmt: skip
    for line in table.splitlines():
        report.add("profile", f"  {line}")


# ------------------------------------------------------------------------------------- ratios and targets


def ratio(a: float | None, b: float | None) -> str:
    return f"{a / b:.2f}x" if a is not None and b else "n/a"


def ratios(report: Report, sizes: Sizes, steps: dict, chunks: dict) -> None:
    section = "ratios"
    b, b2 = sizes.batch, sizes.flops_batch

    def per_precision(name: str, top, bottom) -> None:
        parts = [f"{tag} {ratio(top(tag), bottom(tag))}" for tag in ("fp32", "bf16")]
        report.add(section, f"  {name:<{RATIO_WIDTH}s} {', '.join(parts)}")

    def step(label: str, size: int = b):
        return lambda tag: steps.get((label, size, tag))

    per_precision("plugin overhead: ours / builtin, resnet18 scratch", step(OURS_RESNET), step(BUILTIN))
    for label in (SCRATCH, FINETUNE, FROZEN, FROZEN_NO_CACHE):  # the built-in has no DINOv3 encoder
        per_precision(f"encoder cost: {label} / builtin resnet18 scratch", step(label), step(BUILTIN))
    per_precision("frozen (feature cache) / finetune, dinov3_vits16", step(FROZEN), step(FINETUNE))
    per_precision("frozen, no cache / finetune, dinov3_vits16", step(FROZEN_NO_CACHE), step(FINETUNE))
    per_precision(f"batch {b2} / batch {b} (twice the samples), dinov3_vits16 finetune", step(FINETUNE, b2),
                  step(FINETUNE))  # fmt: skip
    cases = [(label, b) for label in (BUILTIN, OURS_RESNET, SCRATCH, FINETUNE, FROZEN, FROZEN_NO_CACHE)]
    for label, size in [*cases, (FINETUNE, b2)]:
        top, bottom = steps.get((label, size, "bf16")), steps.get((label, size, "fp32"))
        report.add(section, f"  {f'bf16 / fp32: {label}, batch {size}':<{RATIO_WIDTH}s} {ratio(top, bottom)}")
    for scheduler in ("DDIM-10", "DDPM-100"):
        per_precision(f"chunk: ours / builtin, resnet18 {scheduler}",
                      lambda tag, s=scheduler: chunks.get(("ours resnet18", s, tag)),
                      lambda tag, s=scheduler: chunks.get(("builtin diffusion resnet18", s, tag)))  # fmt: skip
    for label in ("builtin diffusion resnet18", "ours resnet18", "ours dinov3_vits16"):
        top, bottom = chunks.get((label, "DDIM-10", "fp32")), chunks.get((label, "DDPM-100", "fp32"))
        report.add(section, f"  {f'chunk DDIM-10 / DDPM-100: {label}':<{RATIO_WIDTH}s} fp32 {ratio(top, bottom)}")


def targets(report: Report, device: torch.device, sizes: Sizes, steps: dict, chunks: dict,
            share: float | None) -> None:  # fmt: skip
    from lerobot_dinov3.policy.precision import choose_precision

    section = "targets"
    if device.type != "cuda":
        report.add(section, "  (cpu dry run: judged on tiny models, so these say nothing about the GPU targets)")

    def verdict(ok: bool) -> str:
        return "met" if ok else "not met"

    overheads = {tag: steps.get((OURS_RESNET, sizes.batch, tag)) for tag in ("fp32", "bf16")}
    overheads = {tag: v / steps[(BUILTIN, sizes.batch, tag)] for tag, v in overheads.items()
                 if v is not None and steps.get((BUILTIN, sizes.batch, tag))}  # fmt: skip
    name = f"plugin overhead <= {MAX_OVERHEAD:.2f}x the built-in (resnet18 scratch, batch {sizes.batch})"
    if overheads:
        figures = ", ".join(f"{tag} {value:.2f}x" for tag, value in overheads.items())
        report.add(section, f"  {name}: {verdict(max(overheads.values()) <= MAX_OVERHEAD)} ({figures})")
    else:
        report.add(section, f"  {name}: not judged: no step times")

    tag = "bf16" if choose_precision("auto", str(device)).use_amp else "fp32"
    ms = chunks.get(("ours dinov3_vits16", "DDIM-10", tag))
    name = f"DDIM-10 chunk, DINOv3-S, batch 1 <= {MAX_DDIM10_MS:.0f} ms ({tag}, what precision=auto picks here)"
    report.add(section, f"  {name}: {verdict(ms <= MAX_DDIM10_MS)} ({ms:.2f} ms)" if ms is not None
               else f"  {name}: not judged: no latency")  # fmt: skip

    name = f"DINOv3-S finetune bf16 batch {sizes.flops_batch} >= {MIN_PEAK_SHARE:.0%} of the dense bf16 peak"
    if share is not None:
        report.add(section, f"  {name}: {verdict(share >= MIN_PEAK_SHARE)} ({share:.1%})")
    else:
        why = "peak unknown" if bf16_peak(device) is None else "no FLOP line"
        report.add(section, f"  {name}: not judged: {why}")


# ------------------------------------------------------------------------------------------------- main


def default_out(device: torch.device) -> Path:
    slug = re.sub(r"[^a-z0-9]+", "-", torch.cuda.get_device_name(device).lower()).strip("-")
    return REPO / "benchmarks" / "results" / f"gpu_check_{slug}.txt"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpu", action="store_true", help="dry run on the CPU: tiny models, no CUDA tests")
    parser.add_argument("--out", type=Path, help="results file (default benchmarks/results/gpu_check_<gpu>.txt)")
    parser.add_argument("--steps", type=int, help="timed training steps per case (default 10; --cpu 2)")
    parser.add_argument("--warmup", type=int, help="warm-up training steps per case (default 3; --cpu 1)")
    parser.add_argument("--repeats", type=int, help="timed chunks per latency case (default 10; --cpu 1)")
    parser.add_argument("--budget-s", type=float,
                        help="wall-clock budget of the whole run (default 480; --cpu: none, every case runs)")  # fmt: skip
    parser.add_argument("--tests-timeout", type=float, default=240.0, help="most seconds the CUDA tests get")
    parser.add_argument("--skip-tests", action="store_true", help="leave the CUDA tests out")
    return parser.parse_args(argv)


SECTION_ORDER = ("machine", "cuda tests", "training step", "chunk latency", "flops", "ratios", "targets", "profile",
                 "errors")  # fmt: skip


def guarded(report: Report, stage: str, fn, default=None):
    """`fn()`, or `default` with the error written to the results file: a broken stage must not lose the
    others' figures, on a machine whose minutes are scarce."""
    try:
        return fn()
    except Exception as err:  # noqa: BLE001
        traceback.print_exc()
        report.add("errors", f"  {stage}: {first_line(err)}")
        return default


def run(args: argparse.Namespace, start: float) -> Path:
    if args.budget_s is None:
        args.budget_s = float("inf") if args.cpu else 480.0
    budget = Budget(args.budget_s - (time.monotonic() - start))
    if args.cpu:
        device = torch.device("cpu")
        if args.out is None:
            raise UserError("--cpu writes a dry run, not a GPU's results: give its path with --out FILE.")
        # Tiny models need no second thread, and a dry run beside a test suite or a training run must not
        # spin against them: on a busy 2-core machine two threads' barriers stalled one chunk for minutes.
        torch.set_num_threads(1)
    else:
        if not torch.cuda.is_available():
            raise UserError("No CUDA device (torch.cuda.is_available() is False); --cpu runs the dry run instead.")
        device = torch.device("cuda")
        torch.backends.cudnn.benchmark = True  # what lerobot-train sets on CUDA
        torch.backends.cuda.matmul.allow_tf32 = True
    for name in ("steps", "warmup", "repeats"):
        value, least = getattr(args, name), 0 if name == "warmup" else 1
        if value is not None and value < least:
            raise UserError(f"--{name} must be at least {least}, got {value}.")
    sizes = dataclasses.replace(CPU_SIZES if args.cpu else GPU_SIZES,
                                **{k: getattr(args, k) for k in ("steps", "warmup", "repeats")
                                   if getattr(args, k) is not None})  # fmt: skip
    report = Report(args.out or default_out(device))
    machine_section(report, device, sizes, args.budget_s)
    report.write()
    steps, chunks, share, kept = {}, {}, None, None
    stages = tqdm(total=4, desc="gpu check", unit="stage")
    with contextlib.ExitStack() as stack:
        if args.cpu:
            from lerobot_dinov3.policy.dinov3_architectures import DINOV3_ARCHITECTURES

            stack.enter_context(mock.patch.dict(DINOV3_ARCHITECTURES["dinov3_vits16"]["config"], TINY_VIT))
        stages.set_postfix_str("cuda tests")
        timeout = min(args.tests_timeout, budget.left() - 150)
        guarded(report, "cuda tests", lambda: cuda_tests(report, args.cpu, args.skip_tests, timeout))
        report.write()
        stages.update()

        stages.set_postfix_str("training step")
        tmp = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        torch.manual_seed(0)
        pretrained = guarded(report, "training step", lambda: save_random_pretrained(tmp, ("dinov3_vits16",)))
        if pretrained is not None:
            reserve = 0 if args.cpu else 60  # what the latency and FLOP stages need on an H100
            steps, kept = guarded(report, "training step",
                                  lambda: training_step(report, device, sizes, pretrained, budget, reserve),
                                  default=({}, None))  # fmt: skip
        report.write()
        stages.update()

        stages.set_postfix_str("chunk latency")
        reserve = 0 if args.cpu else 20
        chunks = guarded(report, "chunk latency", lambda: chunk_latency(report, device, sizes, budget, reserve), {})
        report.write()
        stages.update()

        stages.set_postfix_str("flops")
        share = guarded(report, "flops", lambda: flops(report, device, sizes, kept, steps))
        kept = None
        free(device)
        stages.update()
    stages.close()
    guarded(report, "ratios", lambda: ratios(report, sizes, steps, chunks))
    guarded(report, "targets", lambda: targets(report, device, sizes, steps, chunks, share))
    report.sections = {name: report.sections[name] for name in SECTION_ORDER if name in report.sections}
    report.write()
    return report.path


def main(argv: list[str] | None = None) -> int:
    start = time.monotonic()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")  # random weights only: nothing is downloaded
    args = parse_args(argv)
    try:
        out = run(args, start)
    except UserError as err:
        print(f"gpu_check: {err}", file=sys.stderr)
        return 2
    print(out.read_text())
    print(f"written to {out} in {time.monotonic() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
