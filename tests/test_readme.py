"""The README's published numbers are generated, not typed: its results table is exactly what
`motionprior eval ... --markdown` renders from the committed evaluation."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from motionprior.train.evaluation import eval_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_readme_walk_table_is_the_committed_evaluation() -> None:
    result = json.loads((ROOT / "checkpoints" / "walk" / "eval.json").read_text())
    table = eval_markdown(result)
    assert table in (ROOT / "README.md").read_text()
    # the shipped walk meets its bar on seeds disjoint from the selection's
    assert result["eval_seed"] != result["selection_seed"]
    assert result["episodes"] == 32 and result["seconds_cap"] == 20.0
    assert result["fall_rate"] == 0.0 and result["dtw_pose_error_m"] <= 0.05
    assert result["evaluator"] == 2  # scored by the current pose-error module
    assert len(result["provenance"]["segments"]) == 1


def test_shipped_provenance_is_one_clean_segment() -> None:
    segments = json.loads((ROOT / "checkpoints" / "walk" / "provenance.json").read_text())
    (seg,) = segments["segments"]
    assert seg["dirty"] is False and seg["start_iteration"] == 0
    assert seg["command"][1:] == ["train", "--preset", "walk-ship", "--out", "runs/walk-ship",
                                  "--no-progress"]


def test_eval_refuses_the_selection_seed(tmp_path: Path) -> None:
    import subprocess
    import sys

    policy = ROOT / "checkpoints" / "walk" / "policy.pt"
    p = subprocess.run([sys.executable, "-m", "motionprior.cli.main", "eval", str(policy),
                        "--seed", "100", "--episodes", "1", "--seconds", "0.5", "--out",
                        str(tmp_path / "e.json")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "seed 100 is the seed that selected best.pt" in p.stderr
    assert not (tmp_path / "e.json").exists()


def test_eval_markdown_lists_both_frames_and_every_reference() -> None:
    result = {"checkpoint": "c.pt", "samples": 10, "episodes": 2, "seconds_cap": 1.0,
              "eval_seed": 1234, "selection_seed": 100, "dtw_pose_error_m": 0.2,
              "dtw_local_pose_error_m": 0.04, "local_pose_error_m": 0.05,
              "dtw_pose_error_m/protomotions/amp_humanoid_walk": 0.3,
              "dtw_local_pose_error_m/protomotions/amp_humanoid_walk": 0.06}
    table = eval_markdown(result)
    assert "| DTW pose error vs the training clip, heading frame (m) | 0.0400 |" in table
    assert "| time-aligned pose error, heading frame (m) | 0.0500 |" in table
    assert ("| DTW pose error vs protomotions/amp_humanoid_walk, world axes (m) | 0.3000 |"
            in table)
    assert ("| DTW pose error vs protomotions/amp_humanoid_walk, heading frame (m) | 0.0600 |"
            in table)


def test_readme_generated_blocks_are_their_files() -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location("sync_readme",
                                                  ROOT / "scripts" / "sync_readme.py")
    sync = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sync)
    readme = (ROOT / "README.md").read_text()
    assert sync.BLOCK.search(readme), "the comparison's summary block is missing"
    assert sync.synced(readme) == readme, "run: python scripts/sync_readme.py"
    # a block whose file changed is out of date
    stale = readme.replace("<!-- end generated -->", "typed by hand\n<!-- end generated -->", 1)
    assert sync.synced(stale) != stale


@pytest.mark.slow
def test_demo_from_a_non_editable_install_evaluates_the_shipped_policy(tmp_path: Path) -> None:
    import subprocess
    import sys

    wheel = tmp_path / "wheel"
    p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                        "--no-build-isolation", "-q", "-w", str(wheel), str(ROOT)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    site = tmp_path / "site"
    p = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                        str(site), *map(str, wheel.glob("*.whl"))],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    shipped = site / "motionprior" / "data" / "policies" / "walk.pt"
    assert shipped.read_bytes() == (ROOT / "checkpoints" / "walk" / "policy.pt").read_bytes()
    # the installed copy, not this checkout: run from elsewhere with only site/ on the path
    run = tmp_path / "elsewhere"
    run.mkdir()
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(site), "HOME": str(tmp_path)}
    p = subprocess.run([sys.executable, "-c", "import motionprior, sys; "
                        "from motionprior.cli.main import main; "
                        "print(motionprior.__file__); sys.exit(main(sys.argv[1:]))", "demo",
                        "--train-minutes", "0", "--episodes", "2"], cwd=run, env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines()[0].startswith(str(site))
    assert f"shipped checkpoint {shipped}" in p.stdout and "no shipped checkpoint" not in p.stdout
    assert "fall_rate" in p.stdout


def test_the_efficiency_report_is_what_its_committed_runs_generate() -> None:
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "scripts/efficiency_report.py", "--check"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, "results/efficiency/README.md is stale: run the script"


def test_the_add_report_is_what_its_committed_runs_generate() -> None:
    import subprocess
    import sys

    if not (ROOT / "results/add/runs/walk-add-s0/policy.pt").exists():  # written at its end
        pytest.skip("the ADD run (results/add/runs/walk-add-s0) is not committed yet")
    p = subprocess.run([sys.executable, "scripts/add_report.py", "--check"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
