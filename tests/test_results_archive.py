"""The README's results table is generated from the committed run folders (docs/results/<run>/run.json and the
eval_info files it names), and checked against them."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from lerobot_dinov3.cli import main
from lerobot_dinov3.errors import UserError
from lerobot_dinov3.report import results_archive

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("page", ["README.md", "docs/results/README.md"])
def test_the_results_tables_are_the_committed_runs(page, capsys):
    assert main(["report", str(REPO / "docs" / "results"), "--readme", str(REPO / page), "--check"]) == 0, (
        f"run: lerobot-dinov3 report docs/results --readme {page}"
    )
    assert "matches" in capsys.readouterr().out


def _eval_info(path: Path, successes: int, n: int = 50, coverage: float = 1.0) -> None:
    path.write_text(json.dumps({"overall": {"n_episodes": n, "pc_success": 100 * successes / n,
                                            "avg_max_reward": coverage}}))  # fmt: skip


def _run(folder: Path, **meta) -> Path:
    folder.mkdir(parents=True)
    _eval_info(folder / "eval_info.json", meta.pop("successes", 45))
    base = {"task": "can", "encoder": "resnet18", "current": True, "steps": 3000, "command": "examples/reproduce.sh",
            "cpu": "a CPU", "wall_clock_min": {"all stages": 100.0},
            "evaluations": [{"file": "eval_info.json", "seeds": "100000-100049"}]}  # fmt: skip
    (folder / "run.json").write_text(json.dumps({**base, **meta}))
    return folder


def test_the_table_follows_the_files(tmp_path):
    results = tmp_path / "results"
    _run(results / "can_new", successes=46)
    _run(results / "can_old", successes=10, current=False)
    _run(results / "pusht_a", task="pusht", steps=8000, estimated_min={"training": 300.0}, wall_clock_min={})
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\n{results_archive.BEGIN}\nstale\n{results_archive.END}\n\nafter\n")
    assert main(["report", str(results), "--readme", str(readme), "--check"]) == 1
    assert main(["report", str(results), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert "stale" not in text and text.endswith(f"{results_archive.END}\n\nafter\n")
    assert "**0.92 [0.81, 0.97] (46/50)**" in text and "(10/50)" not in text  # the current run only
    assert "all stages 100 min" in text and "training ~300 min (estimated)" in text
    assert "| Square | ResNet-18 | | not run yet |" in text and "[can_new](results/can_new/)" in text
    assert main(["report", str(results), "--readme", str(readme), "--check"]) == 0
    _eval_info(results / "can_new" / "eval_info.json", 40)  # a file changes: the README no longer matches
    assert main(["report", str(results), "--readme", str(readme), "--check"]) == 1


@pytest.mark.parametrize(
    "change, message",
    [
        ({"steps": "many"}, "run.json: 'steps' must be a int"),
        ({"evaluations": [{"file": "missing.json", "seeds": "1-2"}]}, "cannot read its eval_info"),
        ({"wall_clock_min": {}}, "'wall_clock_min' is empty"),
    ],
)
def test_a_bad_run_file_is_named(tmp_path, change, message):
    _run(tmp_path / "run", **change)
    with pytest.raises(UserError, match=message):
        results_archive.current_runs(tmp_path)


def test_two_current_runs_of_one_cell_are_refused(tmp_path):
    _run(tmp_path / "a")
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    with pytest.raises(UserError, match=r"more than one current run for \[\('can', 'resnet18'\)\]"):
        results_archive.current_runs(tmp_path)


def test_a_curve_per_task_and_cpu_kind(tmp_path):
    run = _run(tmp_path / "can", successes=46)
    _eval_info(run / "eval_info_step_001000.json", 5)
    meta = json.loads((run / "run.json").read_text())
    meta["curve"] = [{"step": 1000, "training_min": 27.0, "file": "eval_info_step_001000.json"},
                     {"step": 3000, "training_min": 82.0, "file": "eval_info.json"}]  # fmt: skip
    (run / "run.json").write_text(json.dumps(meta))
    (current,) = results_archive.current_runs(tmp_path)
    assert [(h, s, e.successes) for h, s, e in results_archive.curve_points(current)] == [(0.45, 1000, 5),
                                                                                         (82 / 60, 3000, 46)]  # fmt: skip
    (path,) = results_archive.plot_curves(tmp_path)
    assert path.name == "curve_can_a_cpu.png" and path.stat().st_size > 10_000
    meta["curve"][0]["file"] = "missing.json"
    (run / "run.json").write_text(json.dumps(meta))
    with pytest.raises(UserError, match="curve point"):
        results_archive.plot_curves(tmp_path)
