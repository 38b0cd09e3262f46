"""`lerobot-dinov3 report` on synthetic grid directories: Table I layout, Wilson intervals, the paper's
numbers beside ours, Push-T coverage, cells not run / failed / without weights, plots, video links."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from lerobot_dinov3.cli import main
from lerobot_dinov3.errors import UserError
from lerobot_dinov3.grid.cells import (
    FAILED,
    GRID_MANIFEST,
    RUNNING,
    WEIGHTS_UNAVAILABLE,
    Cell,
    write_json_atomic,
)
from lerobot_dinov3.report.paper_table import PAPER_TABLE_I
from lerobot_dinov3.stats import wilson_interval

PAPER_TEX = Path(__file__).resolve().parents[2] / "shared" / "seed" / "dinov3-diffusion-policy-paper.tex"


def eval_info(path: Path, successes: int, n: int, coverage: float, videos: int = 0) -> None:
    path.mkdir(parents=True, exist_ok=True)
    overall = {"n_episodes": n, "pc_success": 100.0 * successes / n, "avg_max_reward": coverage, "avg_sum_reward": 0.0}
    (path / "eval_info.json").write_text(json.dumps({"overall": overall}))
    for i in range(videos):
        (path / "videos" / "suite_0").mkdir(parents=True, exist_ok=True)
        (path / "videos" / "suite_0" / f"eval_episode_{i}.mp4").write_bytes(b"\0")


@pytest.fixture
def runs(tmp_path) -> Path:
    runs = tmp_path / "runs"
    lift = Cell(runs, "lift", "resnet18", "scratch")
    eval_info(lift.eval_dir("test", 100), 3, 10, 0.3)
    eval_info(lift.eval_dir("test", 200), 8, 10, 0.8, videos=2)
    eval_info(lift.eval_dir("train", 200), 6, 6, 1.0)
    lift.mark_done(steps=200, episodes={"test": 10, "train": 6})
    pusht = Cell(runs, "pusht", "dinov3_vits16", "finetune")
    eval_info(pusht.eval_dir("test", 50), 1, 5, 0.62)
    pusht.mark_done(steps=50, episodes={"test": 5}, pretrained="/labs/dinov3-copy")
    Cell(runs, "lift", "dinov3_vits16", "frozen").set_status(WEIGHTS_UNAVAILABLE, "gated repo; log in")
    Cell(runs, "lift", "resnet18", "finetune").set_status(FAILED, "lerobot-train exited with 1")
    write_json_atomic(runs / GRID_MANIFEST, {"cells": [["lift", "resnet18", "frozen"]], "runs": []})
    return runs


def read_csv(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def test_report_table_in_table_i_layout(runs, capsys):
    assert main(["report", str(runs)]) == 0
    out = runs / "report"
    md = (out / "report.md").read_text()
    header = "| Task | Architecture | Split | No Pretrained | Dataset | Parameters | Frozen | Finetuning |"
    assert header in md
    low, high = wilson_interval(8, 10)
    row = next(line for line in md.splitlines() if line.startswith("| Lift | ResNet18 | Test |"))
    # last evaluated checkpoint (step 200, not 100), its Wilson interval, and the paper's 1.00 beside it
    assert f"0.80 [{low:.2f}, {high:.2f}] (8/10) · paper 1.00" in row
    assert "| Imagenet-1k | 11.7M |" in row
    assert "failed · paper 1.00" in row  # lift/resnet18/finetune
    assert "not run · paper 1.00" in row  # lift/resnet18/frozen: asked for in grid.json, never started
    train_row = next(line for line in md.splitlines() if line.startswith("| Lift | ResNet18 | Train |"))
    assert "1.00 [0.61, 1.00] (6/6) · paper 1.00" in train_row
    vit_row = next(line for line in md.splitlines() if line.startswith("| Lift | ViT-Small/16 | Test |"))
    assert "weights unavailable · paper 1.00" in vit_row and "LVD-1689M | 21M" in vit_row
    assert "gated repo; log in" in md and "lerobot-train exited with 1" in md
    assert "ViT-Small/16 frozen/finetune cells used weights from `/labs/dinov3-copy`" in md
    # Push-T: success rate and the coverage score, beside the paper's 0.84
    pusht = next(line for line in md.splitlines() if line.startswith("| PushT | ViT-Small/16 | Test |"))
    assert "0.20 [0.04, 0.62] (1/5); coverage 0.62 · paper 0.84" in pusht
    assert "not run · paper 0.67" in pusht
    # rows in the paper's order: PushT before Lift, ResNet18 before ViT, Train before Test
    order = re.findall(r"^\| (\w+) \| ([\w/-]+) \| (Train|Test) \|", md, flags=re.M)
    assert order == [("PushT", "ViT-Small/16", "Train"), ("PushT", "ViT-Small/16", "Test"),
                     ("Lift", "ResNet18", "Train"), ("Lift", "ResNet18", "Test"),
                     ("Lift", "ViT-Small/16", "Train"), ("Lift", "ViT-Small/16", "Test")]  # fmt: skip
    # video links are relative to the report and point at real files
    links = re.findall(r"\]\(([^)]+\.mp4)\)", md)
    assert len(links) == 2 and all((out / link).resolve().is_file() for link in links)
    assert "Report:" in capsys.readouterr().out
    # Folders without the grid's provenance.json (evaluated before it wrote one) report as before, the protocol
    # said to be assumed; one unseeded run per cell: its own row in the seeds table, no aggregate.
    assert "4 evaluation(s) have no provenance.json" in md and "assumed test rows from seeds 100000.." in md
    seeds = [r for r in read_csv(out / "seeds.csv") if (r["task"], r["split"]) == ("lift", "test")]
    assert [(r["seed"], r["final"], r["max"], r["mean_last_k"], r["last_k_checkpoints"]) for r in seeds] == [
        ("config's", "0.8000", "0.8000", "0.5500", "2")
    ]


def test_report_csv_files(runs):
    main(["report", str(runs), "--out", str(runs / "r")])
    table = read_csv(runs / "r" / "table_i.csv")
    assert list(table[0])[:8] == ["Task", "Architecture", "Split", "No Pretrained", "Dataset", "Parameters", "Frozen",
                                  "Finetuning"]  # fmt: skip
    lift_test = next(r for r in table if (r["Task"], r["Architecture"], r["Split"]) == ("Lift", "ResNet18", "Test"))
    assert lift_test["No Pretrained"].startswith("0.80 [") and lift_test["No Pretrained (paper)"] == "1.00"
    assert lift_test["Finetuning"] == "failed" and lift_test["Frozen"] == "not run"
    cells = read_csv(runs / "r" / "cells.csv")
    curve = [
        r
        for r in cells
        if (r["task"], r["encoder"], r["regime"], r["split"]) == ("lift", "resnet18", "scratch", "test")
    ]
    assert [(r["step"], r["successes"], r["selected"]) for r in curve] == [("100", "3", ""), ("200", "8", "yes")]
    low, high = wilson_interval(3, 10)
    assert (float(curve[0]["ci_low"]), float(curve[0]["ci_high"])) == pytest.approx((low, high), abs=1e-4)
    unavailable = [r for r in cells if r["status"] == WEIGHTS_UNAVAILABLE]
    assert unavailable and all(r["step"] == "" for r in unavailable)


def test_report_plots_are_pngs(runs):
    main(["report", str(runs)])
    plots = runs / "report" / "plots"
    names = sorted(p.name for p in plots.glob("*.png"))
    assert names == ["lift_resnet18_scratch.png", "overview.png", "pusht_dinov3_vits16_finetune.png"]
    for path in plots.glob("*.png"):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    md = (runs / "report" / "report.md").read_text()
    assert "![all cells](plots/overview.png)" in md and "(plots/lift_resnet18_scratch.png)" in md


def test_cells_with_no_or_every_success_plot(tmp_path):
    """0/50 and 50/50 have Wilson bounds of exactly 0 and 1 (computed, 0/50's lower bound was 7e-18, a
    negative error bar, and the report died drawing a Push-T cell that never succeeded)."""
    assert wilson_interval(0, 50)[0] == 0.0 and wilson_interval(50, 50)[1] == 1.0
    runs = tmp_path / "runs"
    never = Cell(runs, "pusht", "resnet18", "scratch")
    eval_info(never.eval_dir("test", 1000), 0, 50, 0.13)
    never.mark_done(steps=1000, episodes={"test": 50})
    always = Cell(runs, "lift", "resnet18", "scratch")
    eval_info(always.eval_dir("test", 1200), 50, 50, 1.0)
    always.mark_done(steps=1200, episodes={"test": 50})
    assert main(["report", str(runs)]) == 0
    assert (runs / "report" / "plots" / "pusht_resnet18_scratch.png").is_file()
    assert "0.00 [0.00, 0.07] (0/50)" in (runs / "report" / "report.md").read_text()


def test_select_best_checkpoint(tmp_path):
    runs = tmp_path / "runs"
    cell = Cell(runs, "can", "resnet18", "scratch")
    eval_info(cell.eval_dir("test", 10), 9, 10, 0.9)
    eval_info(cell.eval_dir("test", 20), 4, 10, 0.4)
    cell.mark_done(steps=20)
    main(["report", str(runs), "--no-plots", "--select", "best"])
    md = (runs / "report" / "report.md").read_text()
    assert "0.90 [" in md and "best evaluated" in md and not (runs / "report" / "plots").exists()
    main(["report", str(runs), "--no-plots"])
    assert "0.40 [" in (runs / "report" / "report.md").read_text()


def test_partial_cell_is_labelled(tmp_path):
    runs = tmp_path / "runs"
    cell = Cell(runs, "square", "resnet18", "scratch")
    eval_info(cell.eval_dir("test", 10), 1, 2, 0.5)
    cell.set_status(RUNNING, "evaluating train rows at step 10")
    main(["report", str(runs), "--no-plots"])
    md = (runs / "report" / "report.md").read_text()
    assert "0.50 [0.09, 0.91] (1/2) (in progress or interrupted) · paper 1.00" in md


def test_report_errors(tmp_path):
    from lerobot_dinov3.report.cli import write_report

    with pytest.raises(UserError, match="not a directory"):
        write_report(tmp_path / "missing")
    with pytest.raises(UserError, match="holds no grid cells"):
        write_report(tmp_path)
    assert main(["report", str(tmp_path)]) == 2


@pytest.mark.skipif(not PAPER_TEX.is_file(), reason="paper source not available")
def test_paper_numbers_match_the_latex_table():
    tex = PAPER_TEX.read_text()
    body = tex[tex.index(r"\label{table:all_experiments}") : tex.index(r"\end{tabular}")]
    numbers = [float(x) for x in re.findall(r"(?:\\textbf\{)?(\d\.\d\d)\}?", body)]
    # Table I: per task ResNet18 Train/Test then ViT Train/Test, each row No Pretrained, Frozen, Finetuning
    expected = []
    for task in ("pusht", "lift", "can", "square"):
        for encoder in ("resnet18", "dinov3_vits16"):
            for split in ("train", "test"):
                expected += [PAPER_TABLE_I[(task, encoder, split, r)] for r in ("scratch", "frozen", "finetune")]
    assert numbers == expected
