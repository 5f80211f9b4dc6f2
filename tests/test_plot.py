"""`motionprior plot`: learning-curve PNGs of real and hand-written runs, metrics reading."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from motionprior.viz.plots import moving_average, plot_runs, read_metrics

CLI = [sys.executable, "-m", "motionprior.cli.main"]


def _run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(CLI + args, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "tiny"
    proc = _run(["train", "--preset", "walk", "--out", str(out), "--max-samples", "3072",
                 "--env.num-envs", "64", "--num-steps", "16", "--eval-every", "1",
                 "--eval-episodes", "2", "--eval-seconds", "0.5", "--no-progress"])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


def _adaptive_run(path: Path) -> Path:
    """A run folder written by hand: adaptive weighting with a task, a resume that repeated
    iterations 3-4, a NaN, and a half-written last line (the run is still training)."""
    path.mkdir()
    cfg = {"weighting": {"rule": "adaptive"}, "env": {"task": {"name": "heading"}}}
    (path / "config.yaml").write_text(yaml.safe_dump(cfg))
    rows = [{"iteration": i, "samples": 1000 * i, "wall_s": 10.0 * i, "episode_length": 5.0 + i,
             "reward/style": 0.1 * i, "reward/task": 0.2, "weighting/alpha": 0.5 + 0.01 * i}
            for i in range(1, 5)]
    rows += [{**r, "reward/style": 9.0} for r in rows[2:]]  # resumed from iteration 2
    rows[1]["reward/task"] = float("nan")
    lines = [json.dumps(r) for r in rows] + ['{"iteration": 5, "samp']
    (path / "metrics.jsonl").write_text("\n".join(lines) + "\n")
    return path


def test_read_metrics_supersedes_resumed_iterations_and_skips_partial_line(tmp_path):
    rows = read_metrics(_adaptive_run(tmp_path / "a") / "metrics.jsonl")
    assert [r["iteration"] for r in rows] == [1, 2, 3, 4]
    assert [r["reward/style"] for r in rows] == pytest.approx([0.1, 0.2, 9.0, 9.0])


def test_plot_overlays_runs_and_draws_alpha_only_for_adaptive(tiny_run, tmp_path):
    other = _adaptive_run(tmp_path / "adaptive")
    out = tmp_path / "plots"
    drawn = plot_runs([tiny_run, other], out, x="samples", smooth=3, dpi=50)
    # pose error: time-aligned and DTW lines of the one run that evaluated
    assert drawn["pose_error.png"] == 2
    assert drawn["episode_length.png"] == drawn["reward_style.png"] == 2
    assert drawn["reward_task.png"] == 1 and drawn["alpha.png"] == 1  # the adaptive task run
    for name in drawn:
        img = Image.open(out / name)
        assert img.format == "PNG"
        if name != "learning_curves.png":
            assert img.size == (320, 200)  # 6.4 x 4.0 inches at 50 dpi
    grid = np.asarray(Image.open(out / "learning_curves.png").convert("L"))
    assert grid.shape == (2 * 180, 3 * 260)  # 5 panels in a 2 x 3 grid of 5.2 x 3.6 in
    assert grid.min() < 100 and (grid < 250).mean() > 0.02  # axes, text and lines drawn


def test_series_has_one_point_per_iteration_and_eval(tiny_run):
    from motionprior.viz.plots import load_runs

    (run,) = load_runs([tiny_run])
    x, y = run.series("episode_length", "samples")
    n = len((tiny_run / "metrics.jsonl").read_text().splitlines())
    assert len(x) == n == 3 and np.all(np.diff(x) > 0)
    x, y = run.series("eval/pose_error_m", "samples")
    assert len(x) == 3 and np.all(y > 0)


def test_moving_average_is_trailing_mean():
    y = np.array([1.0, 3.0, 5.0, 7.0])
    np.testing.assert_allclose(moving_average(y, 2), [1.0, 2.0, 4.0, 6.0])
    np.testing.assert_allclose(moving_average(y, 1), y)


def test_plot_cli(tiny_run, tmp_path):
    proc = _run(["plot", str(tiny_run), "-o", str(tmp_path / "p"), "--x", "wall"])
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "p" / "learning_curves.png").is_file()
    assert "alpha" in proc.stdout and "reward_task" in proc.stdout  # reported as without data
    proc = _run(["plot", str(tmp_path / "nowhere")])
    assert proc.returncode == 2 and "metrics.jsonl" in proc.stderr
