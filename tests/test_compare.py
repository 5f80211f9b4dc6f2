"""`motionprior compare` on tiny budgets: runs, skips finished runs, resumes, reports."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from motionprior.cli.compare_cmd import parse_budget
from motionprior.eval.stats import (
    bootstrap_ci95,
    hedges_g,
    holm,
    interquartile_mean,
    mean_ci95,
    permutation_count,
    permutation_p,
    t_critical,
    welch_diff_ci95,
    welch_p,
)

CLI = [sys.executable, "-m", "motionprior.cli.main", "compare"]


def test_parse_budget() -> None:
    assert parse_budget("30m") == (30.0, 10**12)
    assert parse_budget("2h") == (120.0, 10**12)
    assert parse_budget("5M") == (0.0, 5_000_000)
    assert parse_budget("500k") == (0.0, 500_000)
    assert parse_budget("2048") == (0.0, 2048)
    with pytest.raises(ValueError):
        parse_budget("soon")


def test_the_add_arm_trains_walk_add_without_a_task() -> None:
    from motionprior.cli.compare_cmd import CompareArgs, run_config

    cfg = run_config("add", "heading", 4, CompareArgs(budget="5M", num_envs=64))
    assert (cfg.reward, cfg.env.task.name, cfg.seed, cfg.max_samples, cfg.env.num_envs) == (
        "add", "none", 4, 5_000_000, 64)
    assert cfg.env.rsi_prob == 1.0 and cfg.disc.grad_penalty == 1.0


def test_walking_draws_one_command_per_episode_and_the_data_arms_train_their_data() -> None:
    from motionprior.cli.compare_cmd import CompareArgs, run_config
    from motionprior.train.data import build_library

    args = CompareArgs(budget="5M", task="walking")
    for arm in ("amp", "adaptive", "hierarchical", "normadv", "amp-mirror"):
        task = run_config(arm, "walking", 0, args).env.task
        assert (task.name, task.resample_prob, task.speed_min, task.speed_max) == (
            "heading", 0.0, 0.8, 1.3), arm  # 0.8-1.3 m/s holds the walk's 0.98
    assert run_config("amp", "heading", 0, args).env.task.resample_prob > 0
    notask = run_config("amp-notask", "walking", 0, args)
    assert notask.env.task.name == "none" and notask.weighting.w_style == 1.0
    mirror = run_config("amp-mirror", "walking", 0, args).motion
    assert len(build_library(mirror).motions) == 2  # the walk and its mirror
    assert run_config("amp", "walking", 0, args).motion == "walk"


def test_stats_hand_values() -> None:
    mean, half = mean_ci95([1.0, 2.0, 3.0])
    # t(0.975, 2) = 4.302653 (tables); the old table's value for df 11 was df 12's 2.179
    assert mean == 2.0 and half == pytest.approx(4.302653 / 3**0.5, rel=1e-6)
    assert t_critical(11) == pytest.approx(2.200985, rel=1e-6)
    assert permutation_p([1.0, 2.0], [10.0, 11.0]) == pytest.approx(2 / 6)
    assert permutation_p([1.0, 1.0], [1.0, 1.0]) == 1.0
    # Welch: va = 1/3, vb = 5/12, se = sqrt(3/4); df = 4.959 (not floored to 4): t 2.576958
    diff, half = welch_diff_ci95([1.0, 2.0, 3.0], [2.0, 3.0, 4.0, 5.0])
    assert diff == -1.5 and half == pytest.approx(2.576958 * 0.75**0.5, rel=1e-6)
    # Hedges: pooled sd sqrt((2 + 5) / 5), d = -1.5 / 1.1832, J = 1 - 3 / 19
    assert hedges_g([1.0, 2.0, 3.0], [2.0, 3.0, 4.0, 5.0]) == pytest.approx(
        -1.5 / (7 / 5) ** 0.5 * (1 - 3 / 19))
    assert permutation_p([1.0, 2.0, 3.0, 4.0, 5.0], [6.0, 7.0, 8.0, 9.0, 10.0]) == \
        pytest.approx(2 / 252)
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert interquartile_mean([1.0, 2.0, 3.0, 4.0, 100.0]) == 3.0


def test_permutation_test_is_exact_while_small_and_randomised_beyond() -> None:
    assert permutation_count(8, 8) == (12_870, True)
    assert permutation_count(15, 15) == (100_000, False)
    rng = np.random.default_rng(0)
    a, b = rng.normal(0.0, 1.0, 15), rng.normal(1.5, 1.0, 15)
    p = permutation_p(list(a), list(b))  # 1.6e8 relabellings: finishes only by sampling
    assert 0 < p < 1e-3 and p == permutation_p(list(a), list(b))  # seeded
    # the same data's Welch p agrees in order of magnitude
    assert welch_p(list(a), list(b)) < 1e-3
    mean, low, high = bootstrap_ci95(list(a))
    assert low < mean < high and high - low == pytest.approx(2 * 1.96 * a.std() / 15**0.5,
                                                             rel=0.25)


@pytest.mark.slow
def test_compare_runs_resumes_and_reports(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    args = ["--variants", "amp,adaptive,hierarchical", "--task", "none", "--seeds", "2",
            "--budget", "512", "--num-envs", "16", "--episodes", "2", "--seconds", "1",
            "--out", str(out)]
    p = subprocess.run(CLI + args, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    assert "skipping adaptive: adaptive weighting needs a task reward" in p.stdout
    results = json.loads((out / "results.json").read_text())
    assert {(r["variant"], r["seed"]) for r in results["runs"]} == {
        ("amp", 0), ("amp", 1), ("hierarchical", 0), ("hierarchical", 1)}
    assert all(r["samples"] == 512 for r in results["runs"])
    report = (out / "report.md").read_text()
    assert "| amp | 2 |" in report and "| hierarchical | 2 |" in report
    # hierarchical against amp, the answer's one arm: Holm over 1, 2 seeds unpaired
    assert ("Holm-corrected over the 1 arm(s) the answer is about (independent by seed): "
            "hierarchical") in report
    run0 = out / "runs" / "amp-s0"
    assert json.loads((run0 / "eval.json").read_text())["evaluator"] == 2
    assert json.loads((run0 / "eval_seed2.json").read_text())["eval_seed"] == 4321
    # 2 iterations of 256 samples: of the 5 final checkpoints only the end's falls in them
    tail = json.loads((run0 / "eval_tail.json").read_text())["checkpoints"]
    assert [c["samples"] for c in tail] == [512] and "seed2" in results["runs"][0]
    # the clip played back scores ~0 against itself, under amp-s0's env config
    kept = json.loads((out / "playback.json").read_text())
    assert kept["inputs"]["env_of"] == "amp-s0" and kept["scores"] == results["playback"]
    assert kept["scores"]["local_pose_error_m"] == 0.0
    assert kept["scores"]["dtw_local_pose_error_m"] < 2e-3
    assert "## Noise budget" in report and "| evaluation seed |" in report
    assert "| walk played back | – | 0.000 |" in report
    # the evaluated policy is kept small for the commit: the last checkpoint's deployed
    # weights (the moving average)
    from motionprior.train.checkpoint import deployed_weights

    final = torch.load(out / "runs" / "amp-s0" / "final_policy.pt", weights_only=True)
    last = torch.load(out / "runs" / "amp-s0" / "last.pt", weights_only=True)
    assert final["format"] == "motionprior-policy" and final["trainer"]["samples"] == 512
    assert "ema" in last["trainer"]
    assert all(torch.equal(v, deployed_weights(last)[k])
               for k, v in final["trainer"]["ppo"]["policy"].items())

    # a fresh machine's view: the report from finished runs only, the rest listed
    p = subprocess.run(CLI + [*args[:-6], "--seeds", "3", "--report-only", "--episodes", "2",
                              "--seconds", "1", "--out", str(out)],
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    assert "still to run: amp-s2, hierarchical-s2" in (out / "report.md").read_text()
    assert not (out / "runs" / "amp-s2").exists()
    assert json.loads((out / "playback.json").read_text()) == kept  # reused, not recomputed

    (out / "runs" / "amp-s1" / "eval.json").unlink()  # an interrupted run
    p = subprocess.run(CLI + args, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    assert "amp-s0: finished, skipped" in p.stdout
    assert "amp-s1: resuming" in p.stdout

    # an older evaluator's run is re-scored from its committed final policy, nothing trained
    old = json.loads((run0 / "eval.json").read_text())
    (run0 / "eval.json").write_text(json.dumps({**old, "evaluator": 1}))
    (run0 / "eval_best.json").write_text("{}")
    (run0 / "last.pt").unlink()
    p = subprocess.run(CLI + [*args, "--reevaluate"], capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 0, p.stderr
    assert "amp-s0: re-evaluating final_policy.pt" in p.stdout
    assert "amp-s1: finished, skipped" in p.stdout
    new = json.loads((run0 / "eval.json").read_text())
    assert new["evaluator"] == 2 and new["dtw_local_pose_error_m"] == pytest.approx(
        old["dtw_local_pose_error_m"])
    assert not (run0 / "eval_best.json").exists() and not (run0 / "last.pt").exists()


def test_compare_bad_input(tmp_path: Path) -> None:
    p = subprocess.run(CLI + ["--variants", "amp,magic", "--out", str(tmp_path / "x")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "magic" in p.stderr
    p = subprocess.run(CLI + ["--variants", "amp,amp-data", "--out", str(tmp_path / "x")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "the amp-data arm needs --dataset" in p.stderr
    p = subprocess.run(CLI + ["--dataset", "walk", "--out", str(tmp_path / "x")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "add amp-data to --variants" in p.stderr
    p = subprocess.run(CLI + ["--budget", "soon", "--out", str(tmp_path / "y")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "budget" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_report_flags_arms_that_fall_and_clips_rate_intervals(tmp_path: Path) -> None:
    from types import SimpleNamespace

    from motionprior.eval.report import write_report

    def run(variant, seed, dtw, fall):
        walking = {"dtw_local_pose_error_m": dtw, "dtw_local_pose_error_m/walk": dtw,
                   "dtw_local_pose_error_m/other/walk2": 0.7, "fall_rate": fall}
        return {"variant": variant, "seed": seed, "run": str(tmp_path / f"{variant}{seed}"),
                "dtw_local_pose_error_m": dtw + 0.5, "local_pose_error_m": dtw,
                "dtw_pose_error_m": 9.0, "fall_rate": 0.25,
                "dtw_local_pose_error_m/walk": dtw, "dtw_local_pose_error_m/other/walk2": 0.8,
                **{f"walking/{k}": v for k, v in walking.items()},
                "samples": 1000, "wall_clock_s": 60.0}

    results = [run("amp", 0, 0.05, 0.0), run("amp", 1, 0.06, 0.1),
               run("tracking", 0, 0.2, 1.0), run("tracking", 1, 0.3, 0.9),
               run("hierarchical", 0, 0.045, 0.0), run("hierarchical", 1, 0.055, 0.0)]
    # amp-s0 kept 2 final checkpoints (its score: their mean) and has a second eval seed
    results[0]["tail"] = [{"samples": 900, "dtw_local_pose_error_m": 0.046, "fall_rate": 0.25},
                          {"samples": 1000, "dtw_local_pose_error_m": 0.05, "fall_rate": 0.0}]
    results[0]["seed2"] = {"dtw_local_pose_error_m": 0.052}
    results[0]["provenance"] = {"segments": [{"commit": "abcdef0123", "dirty": False,
                                              "host_cores": 2, "cpu": "Test CPU @ 2GHz"}]}
    results[1]["provenance"] = {"segments": [{"commit": "abcdef0123", "dirty": True,
                                              "host_cores": 16}]}
    for seed, second in ((0, 0.04), (1, 0.06)):  # amp's periodic evaluations
        folder = tmp_path / f"amp{seed}"
        folder.mkdir()
        folder.joinpath("metrics.jsonl").write_text("\n".join(json.dumps(d) for d in (
            {"samples": 1_000_000, "eval/dtw_local_pose_error_m": 0.08, "eval/fall_rate": 0.0},
            {"samples": 2_000_000, "eval/dtw_local_pose_error_m": second, "eval/fall_rate": 0.0},
            {"samples": 3_000_000, "eval/dtw_local_pose_error_m": 0.03, "eval/fall_rate": 0.0})))
    args = SimpleNamespace(out=tmp_path, variants="amp,tracking", task="heading",
                           motion="walk", dataset=None, budget="1M", seeds=2, episodes=4,
                           seconds=5.0)
    playback = {"dtw_local_pose_error_m": 0.0, "dtw_local_pose_error_m/other/walk2": 0.0312,
                "dtw_pose_error_m": 0.0}
    written = write_report(args, results, remaining=("amp-s2",), playback=playback)
    # what it wrote, and only that, is what `compare --commit` commits (no alpha: no adaptive)
    assert sorted(p.name for p in written) == ["fall_rate.png", "learning_curves.png",
                                                "report.md", "results.json", "summary.md"]
    assert all(p.exists() for p in written)
    text = (tmp_path / "report.md").read_text()
    table, versus = text.split("| arm | against amp")
    versus, statistics = versus.split("### Primary metric per arm, and against amp")
    # 2 seeds: a bootstrap mean can only be 0.2, 0.25 or 0.3; tracking closes its own gap
    row = next(line for line in statistics.splitlines() if line.startswith("| tracking |"))
    assert row.startswith("| tracking | 2 | 0.2500 [0.2000, 0.3000] | – |")
    assert row.endswith("| 1.00 | none |")  # gap share, then the decision
    table, world = table.split("### World axes")
    table, task = table.split("### Under the task's own commands")
    assert "| 9.000 ± 0.000 |" in world and "9.000" not in table + task  # dtw_pose_error_m
    # walking is primary: its numbers, not the task's (dtw + 0.5, other/walk2 0.8)
    assert "| 0.548 ± 0.006 |" not in table and "| 0.800 ± 0.000 |" in task
    # the played-back row: its pose errors in their columns, '–' where it has none
    assert "| walk played back | – | 0.000 | 0.031 | – |" in table
    assert "| walk played back | – | 0.000 | – |\n" in world
    # a reference that is the training clip repeats "DTW vs training clip": left out
    assert "DTW vs walk " not in text and "| walking: DTW vs other/walk2 (m) |" in table
    rows = {line.split("|")[1].strip(): line for line in table.splitlines()
            if line.startswith("| ")}
    against = {line.split("|")[1].strip(): line for line in versus.splitlines()
               if line.startswith("| ")}
    assert "did not learn to walk" in against["tracking"]
    assert "did not learn to walk" not in against["amp"]
    # amp-s0 scores the mean of its final checkpoints, 0.048: amp's mean is 0.054
    assert rows["amp"].startswith("| amp | 2 | 0.054 ± ")
    # amp's walking fall rates are amp-s0's checkpoint mean 0.125 and amp-s1's 0.1: their
    # interval, 0.1125 ± 12.706 * 0.0125 = 0.1125 ± 0.159, is clipped to [0, 1]
    assert "0.113 [0.000, 0.271]" in rows["amp"]
    assert rows["amp"].endswith("| 1,000 | 1 |")  # samples and training minutes per run
    assert "0.950 [0.315, 1.000]" in rows["tracking"]
    # tracking - amp = 0.196 m; Welch: se = sqrt(0.005/2 + 0.000072/2) = 0.05036,
    # df = se^4 / (va^2 + vb^2) = 1.029, t(0.975, 1.029) = 11.896 (df 1 would be 12.706)
    # 2 pairs give no correlation: the independent analysis, Welch's interval
    assert ("no difference larger than 795.1 mm (95% interval -403.1 to +795.1 mm, p = 0.333, "
            "uncorrected)") in against["tracking"]
    assert "**Incomplete**: 1 run(s) still to run: amp-s2." in text
    assert ("Commits of the runs: abcdef0, abcdef0 (dirty); machines: 2 cores, Test CPU @ 2GHz; "
            "16 cores, CPU not recorded.") in text
    per_run = {line.split("|")[1].strip(): line for line in text.split("### Per run")[1]
               .splitlines() if line.startswith("| ")}
    # the final policy's fall rate beside the kept checkpoints' mean
    assert "| 0.0500 | 0.0520 | 0.0480 (2) | 0.0000 | 0.1250 (2) | 0.5500 |" in per_run["amp-s0"]
    assert "| 0.0600 | – | – | 0.1000 | – | 0.5600 | – |" in per_run["amp-s1"]
    # its trend: (0.05 - 0.046) m over 100 samples = 40,000 mm per 1M samples, still rising
    assert per_run["amp-s0"].endswith("| 0.5500 | +40000.0 |")
    assert "median per arm in mm per 1M samples (seeds): amp +40000.0 (1)." in text
    # the noise budget: eval seed (0.05 - 0.052)^2 / 2 -> sd 1.4 mm; checkpoints 0.046, 0.05:
    # sd 2.83 mm observed, less the evaluation part: sqrt(8e-6 - 2e-6) = 2.4 mm
    noise = text.split("## Noise budget")[1].split("## Answer")[0]
    assert "| evaluation seed | 1.4 | 1 |" in noise and "| checkpoint | 2.4 | 1 |" in noise
    # fall-free and <= 0.10 m at 1M on both seeds; 0.05 m: seed 0 at 2M, seed 1 at 3M
    assert "| 1.0M; 2/2 | 1.0M; 2/2 | 2.5M; 2/2 |" in against["amp"]
    assert "| –; 0/2 |" in against["tracking"]  # no periodic evaluations
    # the README's summary: the main table with its played-back row, then the answer paragraph
    summary = (tmp_path / "summary.md").read_text()
    rows_md, paragraph = summary.rstrip("\n").split("\n\n")
    assert rows_md in text
    assert rows_md.startswith("| arm | seeds | walking: DTW vs training clip (m) |")
    assert rows_md.endswith("| walk played back | – | 0.000 | 0.031 | – | – | – |")
    assert paragraph.startswith("**Interim: 1 run(s) still to run.**") and paragraph in text
    assert "resolves differences of" in paragraph
    # amp-s0's trend is positive, the only AMP-arm trend: none negative
    assert "was negative in 0 of 1 AMP-arm runs" in paragraph
    assert "compared at 1M samples, not where they would settle." in paragraph
    assert (tmp_path / "learning_curves.png").stat().st_size > 0
    assert (tmp_path / "fall_rate.png").stat().st_size > 0


def test_git_commit_waits_for_the_index_and_keeps_checkpoints_out(tmp_path: Path,
                                                                  capsys) -> None:
    import threading

    from motionprior.cli.compare_cmd import git_commit

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(tmp_path), *args], capture_output=True,
                              text=True, check=True).stdout

    git("init", "-q")
    git("config", "user.email", "t@example.org")
    git("config", "user.name", "t")
    (tmp_path / ".gitignore").write_text("*.pt\n")
    run = tmp_path / "runs" / "amp-s0"
    run.mkdir(parents=True)
    (run / "eval.json").write_text("{}")
    (run / "last.pt").write_bytes(b"x")
    lock = tmp_path / ".git" / "index.lock"  # another git command holds the index
    lock.write_text("")
    threading.Timer(0.5, lock.unlink).start()
    git_commit([run], "amp-s0 finished")
    assert git("log", "--format=%s").split("\n")[0] == "amp-s0 finished"
    assert git("ls-files").split() == ["runs/amp-s0/eval.json"]
    git_commit([run], "again")  # nothing new: no commit, no warning
    assert "warning" not in capsys.readouterr().err
    assert git("rev-list", "--count", "HEAD").strip() == "1"


def test_answer_decides_each_change_and_the_custom_data_holm_corrected() -> None:
    from motionprior.eval.report import summarise
    from motionprior.eval.verdicts import answer

    def runs(variant, values, fall=0.0, task=0.9):
        return [{"variant": variant, "seed": i, "run": f"/nonexistent/{variant}{i}",
                 "walking/dtw_local_pose_error_m": v, "walking/fall_rate": fall,
                 "walking/task_reward": task + 0.001 * (i % 3)}
                for i, v in enumerate(values)]

    amp = [0.090, 0.091, 0.092, 0.093, 0.094, 0.095, 0.096, 0.097]
    wobble = [0.0004, -0.0006, 0.0002, -0.0003, 0.0005, -0.0001, 0.0003, -0.0004]
    results = (runs("amp", amp) + runs("hierarchical", [v - 0.02 for v in amp], task=0.8)
               + runs("adaptive", [a + w for a, w in zip(amp, wobble, strict=True)])
               + runs("amp-data", [3 * v for v in amp], fall=0.9)
               + runs("tracking", [v - 0.04 for v in amp])
               + runs("add", [v - 0.03 for v in amp])
               + runs("amp-notask", [v - 0.05 for v in amp]))
    summary = summarise(results)
    h = summary["hierarchical"]["vs_amp"]
    # seed by seed hierarchical = amp - 0.02: r = 1, so the paired analysis; of 2^8 sign flips
    # only the two extreme ones reach |mean| 0.02: p = 2/256. Holm's family is the 3 answered
    # arms (adaptive, hierarchical, amp-data), not the context arms: 3 x 2/256
    assert h["analysis"] == "paired" and h["paired"]["pairs"] == 8 and h["family"]
    assert h["p_test"] == pytest.approx(2 / 256) and h["p_holm"] == pytest.approx(6 / 256)
    assert h["diff"] == pytest.approx([-0.02, 0.0], abs=1e-12)
    assert h["decision"] == "lower"
    assert summary["amp-data"]["vs_amp"]["decision"] == "higher"
    assert summary["adaptive"]["vs_amp"]["decision"] == "none"
    for context in ("tracking", "add", "amp-notask"):
        e = summary[context]["vs_amp"]
        assert not e["family"] and "p_holm" not in e and e["decision"] == "lower"
    # (amp - arm) / (amp - tracking) = 0.02 / 0.04; ADD 0.03 / 0.04
    assert h["gap_share"] == pytest.approx(0.5)
    assert summary["add"]["vs_amp"]["gap_share"] == pytest.approx(0.75)
    assert "iqm" in summary["amp"]["walking/dtw_local_pose_error_m"]  # 8 seeds
    text = answer(summary, "walking/dtw_local_pose_error_m", "DTW vs walk (m)", "10M")
    assert "amp's DTW vs walk is 0.093 ± 0.002 m over 8 seed(s)" in text
    assert "fall rate at most 0.000 on every seed" in text
    d = np.array(wobble)
    far = 1000 * (abs(d.mean()) + 2.364624 * d.std(ddof=1) / 8**0.5)  # t(0.975, 7)
    assert ("Holm-corrected over the 3 arm(s) the answer is about (paired by seed): adaptive: "
            f"no difference larger than {far:.1f} mm") in text
    assert ("hierarchical lowers the error by 20.0 mm (95% interval -20.0 to -20.0 mm, Holm p = "
            "0.023)") in text
    assert "amp-data raises the error by 187.0 mm" in text
    # the lower error is reported with what it cost: a task reward below amp's on every seed
    assert ("hierarchical's lower error comes with fall rate 0.000 (amp 0.000), task reward "
            "0.801 (amp 0.901): bought with a lower task reward than amp.") in text
    # the context arms beside the answer, uncorrected, never counted as a change
    assert ("Beside them: amp-notask (amp without the task: what the task costs) lowers the "
            "error by 50.0 mm (95% interval -50.0 to -50.0 mm, p = 0.008, uncorrected); "
            "tracking (the tracking baseline: follows the clip frame by frame, no task) lowers "
            "the error by 40.0 mm") in text
    assert "Did not learn to walk at this budget: amp-data." in text
    assert "Interim" not in text and "Bonferroni" not in text
    interim = answer(summary, "walking/dtw_local_pose_error_m", "x (m)", "10M", 3)
    assert interim.startswith("**Interim: 3 run(s) still to run.**")


def test_provenance_names_the_machine() -> None:
    from motionprior.train.provenance import new_segment

    seg = new_segment(0, 0, argv=["motionprior", "train"])
    assert seg["host_cores"] >= 1 and seg["command"] == ["motionprior", "train"]
    assert isinstance(seg["cpu"], str) and seg["cpu"].strip()
    assert seg["commit"] is None or len(seg["commit"]) == 40


def test_one_seed_a_side_is_undecided() -> None:
    from motionprior.eval.report import summarise
    from motionprior.eval.verdicts import verdict

    summary = summarise([{"variant": "amp", "seed": 0, "run": "/nonexistent/a",
                          "walking/dtw_local_pose_error_m": 0.09},
                         {"variant": "adaptive", "seed": 0, "run": "/nonexistent/b",
                          "walking/dtw_local_pose_error_m": 0.06}])
    assert verdict("adaptive", summary["adaptive"]) == (
        "undecided (too few seeds for an interval), g undefined")


def test_three_paired_seeds_cannot_resolve_and_an_interval_with_0_bounds_the_difference(
        ) -> None:
    from motionprior.eval.report import summarise
    from motionprior.eval.verdicts import verdict

    def runs(variant, values):
        return [{"variant": variant, "seed": i, "run": f"/nonexistent/{variant}{i}",
                 "walking/dtw_local_pose_error_m": v, "walking/fall_rate": 0.0}
                for i, v in enumerate(values)]

    summary = summarise(runs("amp", [0.090, 0.092, 0.094])
                        + runs("hierarchical", [0.070, 0.072, 0.074])  # 20 mm below, r = 1
                        + runs("adaptive", [0.088, 0.094, 0.090]))  # around amp
    h, a = summary["hierarchical"]["vs_amp"], summary["adaptive"]["vs_amp"]
    # 3 pairs: 8 sign flips, the smallest two-sided p is 2/8; Holm over 2 arms
    assert h["analysis"] == "paired" and h["p_test"] == pytest.approx(0.25)
    assert h["decision"] == "unresolved" and a["decision"] == "none"
    assert verdict("hierarchical", summary["hierarchical"]).startswith(
        "20.0 mm lower, not resolved after the correction (95% interval -20.0 "
        "to -20.0 mm, Holm p = 0.500)")
    # adaptive - amp per seed: -2, +2, -4 mm: mean -1.33, sd 3.06, t(0.975, 2) = 4.303
    far = 1.3333 + 4.302653 * 3.05505 / 3**0.5
    assert verdict("adaptive", summary["adaptive"]).startswith(
        f"no difference larger than {far:.1f} mm")


def test_playback_is_0_on_the_training_clip_and_the_gap_to_another() -> None:
    from motionprior.env.imitation import EnvConfig
    from motionprior.eval.policy_eval import playback_score
    from motionprior.motion.io import load_motion
    from motionprior.sim.kinematics import with_kinematics
    from motionprior.train.data import build_library

    refs = {name: with_kinematics(load_motion(name)) for name in ("run", "walk")}
    scores = playback_score(build_library("walk"), EnvConfig(nthread=1), 3, 1.0, refs)
    for key in ("pose_error_m", "local_pose_error_m"):  # time-aligned: exactly the clip
        assert scores[key] == 0.0
    # matched: the reference resampled to 4x the rollout's rate, a quarter-frame apart at most
    for key in ("dtw_pose_error_m", "dtw_local_pose_error_m", "dtw_local_pose_error_m/walk"):
        assert scores[key] < 2e-3
    # the walk as an extra reference is tiled: each world's start phase costs nothing; a run
    # is a different motion
    assert scores["dtw_local_pose_error_m/run"] > 0.1  # 0.136 measured


def test_eight_seeds_report_the_interquartile_mean_and_a_bootstrap_interval() -> None:
    from motionprior.eval.report import summarise

    values = [0.05, 0.06, 0.061, 0.062, 0.063, 0.064, 0.07, 0.20]  # one seed failed
    summary = summarise([{"variant": "amp", "seed": i, "run": f"/nonexistent/{i}",
                          "walking/dtw_local_pose_error_m": v} for i, v in enumerate(values)])
    e = summary["amp"]["walking/dtw_local_pose_error_m"]
    assert e["iqm"] == pytest.approx(np.mean([0.061, 0.062, 0.063, 0.064]))  # middle four
    mean, low, high = e["bootstrap_ci95"]
    assert mean == pytest.approx(np.mean(values)) and low < 0.063 < mean < high < 0.2


def test_the_plan_is_seed_major_with_fewer_tracking_seeds_and_the_design_heads_the_report(
        tmp_path: Path) -> None:
    from types import SimpleNamespace

    from motionprior.cli.compare_cmd import CompareArgs, run_plan
    from motionprior.eval.report import write_report

    args = CompareArgs(seeds=5, tracking_seeds=3, first_seed=10)
    plan = run_plan(args, ["amp", "tracking", "add"])
    assert plan[:3] == [(10, "amp"), (10, "tracking"), (10, "add")]
    assert [s for s, v in plan if v == "tracking"] == [10, 11, 12]
    assert [s for s, v in plan if v == "add"] == [10, 11, 12, 13, 14] and len(plan) == 13
    design = tmp_path / "DESIGN.md"
    design.write_text("Arms: amp, tracking. Seeds: 5 (tracking 3).\n")
    runs = [{"variant": v, "seed": i, "run": f"/nonexistent/{v}{i}",
             "walking/dtw_local_pose_error_m": x + 0.001 * i}
            for v, x in (("amp", 0.06), ("tracking", 0.02)) for i in range(3)]
    ns = SimpleNamespace(out=tmp_path, variants="amp,tracking", task="walking", seeds=5,
                         tracking_seeds=3, budget="5M", motion="walk", episodes=2, seconds=1.0,
                         dataset=None, reference=(), design=design)
    write_report(ns, runs, remaining=("amp-s3",))
    text = (tmp_path / "report.md").read_text()
    assert ("## Design (fixed before the first run; amendments, if any, at its end)\n\n"
            "Arms: amp, tracking. Seeds: 5 (tracking 3).\n") in text
    assert "Budget per run: 5M; 5 seed(s) (tracking 3)." in text


def test_the_holm_answer_says_lowers_raises_or_no_difference_larger_than_x() -> None:
    from motionprior.eval.report import summarise
    from motionprior.eval.versus import holm_answer

    def runs(variant, values):
        return [{"variant": variant, "seed": i, "run": f"/nonexistent/{variant}{i}",
                 "walking/dtw_local_pose_error_m": v} for i, v in enumerate(values)]

    amp = [0.060, 0.064, 0.058, 0.066, 0.061, 0.063, 0.059, 0.065]
    noise = [0.001, -0.002, 0.0015, -0.001, 0.002, -0.0015, 0.0005, -0.0005]
    summary = summarise(runs("amp", amp)
                        + runs("hierarchical",
                               [a - 0.01 + n for a, n in zip(amp, noise, strict=True)])
                        + runs("adaptive", [a + n for a, n in zip(amp, noise, strict=True)]))
    text = holm_answer(summary)
    # 8 pairs, every hierarchical seed 10 mm below its amp seed: sign flips p = 2/256;
    # Holm over 2 arms: 2 x 0.0078 = 0.016
    assert text.startswith("Holm-corrected over the 2 arm(s) the answer is about (paired by "
                           "seed)")
    assert "hierarchical lowers the error by 10.0 mm (95% interval" in text
    assert "Holm p = 0.016)" in text
    # adaptive = amp + noise (mean 0): the interval's far end bounds the difference
    d = np.array(noise)
    far = 1000 * (abs(d.mean()) + 2.364624 * d.std(ddof=1) / 8**0.5)  # t(0.975, 7)
    assert f"adaptive: no difference larger than {far:.1f} mm" in text


def test_a_seed_gives_every_walking_arm_the_same_starts_and_initial_policy() -> None:
    """The pairing the analysis relies on: under one seed amp, adaptive and hierarchical start
    from the same worlds and the same policy weights (their observations have one shape);
    another seed starts elsewhere."""
    from motionprior.cli.compare_cmd import CompareArgs, run_config
    from motionprior.train.data import build_library
    from motionprior.train.trainer import Trainer

    args = CompareArgs(num_envs=4, nthread=1, budget="8k")
    library = build_library("walk")

    def start(variant: str, seed: int) -> tuple[torch.Tensor, list[torch.Tensor]]:
        t = Trainer(run_config(variant, "walking", seed, args), library)
        return t.obs.clone(), [p.detach().clone() for p in t.ppo.policy.parameters()]

    obs, weights = start("amp", 3)
    for variant in ("adaptive", "hierarchical"):
        o, w = start(variant, 3)
        assert torch.equal(o, obs) and all(torch.equal(a, b) for a, b in zip(w, weights,
                                                                               strict=True))
    o, w = start("amp", 4)
    assert not torch.equal(o, obs)
    assert not all(torch.equal(a, b) for a, b in zip(w, weights, strict=True))
