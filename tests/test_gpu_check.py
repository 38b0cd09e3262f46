"""benchmarks/gpu_check.py's dry run on the CPU: every stage runs and its results file has every section and
line, so a broken script is caught here, before GPU time is spent on it."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from conftest import REPO, subprocess_env

SCRIPT = REPO / "benchmarks" / "gpu_check.py"

TRAINING_CASES = [
    ("builtin diffusion resnet18 scratch", 2),
    ("ours resnet18 scratch", 2),
    ("ours dinov3_vits16 scratch", 2),
    ("ours dinov3_vits16 finetune", 2),
    ("ours dinov3_vits16 frozen (feature cache)", 2),
    ("ours dinov3_vits16 frozen, no cache", 2),
    ("ours dinov3_vits16 finetune", 4),  # the FLOP line's batch (64 on a GPU)
]
LATENCY_CASES = [f"{who} {scheduler}" for scheduler in ("DDIM-10", "DDPM-100")
                 for who in ("builtin diffusion resnet18", "ours resnet18", "ours dinov3_vits16")]  # fmt: skip
SECTIONS = ["machine", "cuda tests", "training step", "chunk latency", "flops", "ratios", "targets", "profile"]
MACHINE = ["mode: cpu dry run", "gpu: ", "driver: ", "torch: ", "packages: ", "cpu: ", "precision=auto here: ",
           "bf16 dense peak: peak unknown", "sizes: batch 2 ", "date: ", "command: "]  # fmt: skip
FIGURE = r"\d+\.\d+ ms"


def sections(text: str) -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    current = None
    for line in text.splitlines():
        if re.fullmatch(r"\[[a-z ]+\]", line):
            current = found.setdefault(line[1:-1], [])
        elif current is not None and line.strip():
            current.append(line)
    return found


def one_line(lines: list[str], *fragments: str) -> str:
    matches = [line for line in lines if all(fragment in line for fragment in fragments)]
    assert len(matches) == 1, f"{fragments}: {matches}"
    return matches[0]


@pytest.mark.slow
def test_cpu_dry_run_writes_every_section_and_line(tmp_path):
    out = tmp_path / "gpu_check.txt"
    result = subprocess.run([sys.executable, str(SCRIPT), "--cpu", "--out", str(out)], capture_output=True,
                            text=True, cwd=REPO, env=subprocess_env(), timeout=840)  # fmt: skip
    assert result.returncode == 0, result.stderr[-4000:]
    text = out.read_text()
    found = sections(text)
    assert list(found) == SECTIONS, list(found)  # in this order, and no [errors]
    assert "failed:" not in text
    for start in MACHINE:
        assert any(line.startswith(start) for line in found["machine"]), start
    assert found["cuda tests"] == [one_line(found["cuda tests"], "pytest -m cuda tests/test_cuda.py: skipped: --cpu")]

    for label, size in TRAINING_CASES:
        for tag in ("fp32", "bf16"):
            line = one_line(found["training step"], f"  {label} ", f" batch {size} ", f" {tag} ")
            assert re.search(FIGURE, line) or "skipped: " in line, line
    for name in LATENCY_CASES:
        for tag in ("fp32", "bf16"):
            line = one_line(found["chunk latency"], f"  {name} ", " batch 1 ", f" {tag} ")
            assert re.search(FIGURE, line) or "skipped: " in line, line

    flop = one_line(found["flops"], "ours dinov3_vits16 finetune", " batch 4 ", " bf16 ")
    assert re.search(r"TFLOP per step .* = [\d.e+-]+ TFLOP/s \(peak unknown\)", flop), flop
    assert "self CPU time" in found["profile"][0] and len(found["profile"]) > 5  # its table

    for fragment in ("plugin overhead: ours / builtin, resnet18 scratch",
                     "encoder cost: ours dinov3_vits16 finetune / builtin resnet18 scratch",
                     "frozen (feature cache) / finetune", "frozen, no cache / finetune", "batch 4 / batch 2",
                     "bf16 / fp32: ours dinov3_vits16 scratch, batch 2", "chunk: ours / builtin, resnet18 DDIM-10",
                     "chunk DDIM-10 / DDPM-100: ours dinov3_vits16"):  # fmt: skip
        assert re.search(r"\d\.\d\dx", one_line(found["ratios"], fragment)), fragment

    targets = found["targets"]
    assert targets[0].startswith("  (cpu dry run")
    assert re.search(r"plugin overhead <= 1\.05x .*: (met|not met) \(fp32 [\d.]+x, bf16 [\d.]+x\)",
                     one_line(targets, "plugin overhead"))  # fmt: skip
    assert re.search(r"batch 1 <= 15 ms .*: (met|not met) \([\d.]+ ms\)", one_line(targets, "DDIM-10 chunk"))
    assert one_line(targets, ">= 40% of the dense bf16 peak").endswith(": not judged: peak unknown")


@pytest.mark.slow
def test_the_cuda_tests_stage_counts_what_pytest_reports(tmp_path, monkeypatch):
    """The stage the dry run leaves out, run for real where it can be: without a GPU every CUDA test is
    skipped, and the counts and each skip's reason come from pytest's JUnit XML."""
    import torch

    if torch.cuda.is_available():
        pytest.skip("on a GPU this stage runs the CUDA tests themselves: gpu_check.py's job")
    monkeypatch.delenv("LEROBOT_DINOV3_CUDA_TESTS_DEVICE", raising=False)
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    import gpu_check

    report = gpu_check.Report(tmp_path / "gpu_check.txt")
    gpu_check.cuda_tests(report, cpu=False, skip=False, timeout=600)
    summary, *problems = report.sections["cuda tests"]
    assert re.fullmatch(r"pytest -m cuda tests/test_cuda.py: 0 passed, 0 failed, 0 errors, 6 skipped in \d+ s", summary)
    assert len(problems) == 6 and all(
        re.fullmatch(r"  skipped: test_\w+(\[\w+\])?: .*needs a CUDA GPU.*", line) for line in problems
    ), problems
    assert (tmp_path / "gpu_check.txt").read_text().startswith("[cuda tests]\npytest -m cuda")


@pytest.mark.slow
def test_bad_invocations_are_one_line_errors(tmp_path):
    """Without a GPU the script asks for the dry run, and the dry run asks for its own results path (its
    figures must not land where a GPU's are kept)."""
    import torch

    runs = [[], ["--cpu"], ["--cpu", "--out", str(tmp_path / "x.txt"), "--steps", "0"]]
    expected = ["No CUDA device", "--cpu writes a dry run", "--steps must be at least 1"]
    if torch.cuda.is_available():
        runs, expected = runs[1:], expected[1:]
    for args, message in zip(runs, expected, strict=True):
        result = subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, cwd=REPO,
                                env=subprocess_env(), timeout=300)  # fmt: skip
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2 and len(lines) == 1, result.stderr[-2000:]
        assert lines[0].startswith("gpu_check: ") and message in lines[0], lines
