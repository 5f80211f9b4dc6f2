"""Training loop: exact resume, AMP learning on a toy problem, CLI smoke runs."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from motionprior.amp.discriminator import DiscriminatorConfig
from motionprior.amp.prior import AdversarialPrior, StyleTerm
from motionprior.rl.ppo import PPO, PPOConfig
from motionprior.train.checkpoint import deployed_weights, export_policy, load_checkpoint
from motionprior.train.config import TrainConfig
from motionprior.train.data import build_library
from motionprior.train.evaluation import evaluate_checkpoint
from motionprior.train.presets import preset_config
from motionprior.train.trainer import Trainer

CLI = [sys.executable, "-m", "motionprior.cli.main"]


@pytest.fixture(scope="module")
def walk_library():
    return build_library("walk")


def _small(cfg: TrainConfig) -> TrainConfig:
    return replace(cfg, num_steps=8, env=replace(cfg.env, num_envs=8, nthread=1),
                   disc=replace(cfg.disc, batch_size=32, replay_size=256),
                   ppo=replace(cfg.ppo, actor_hidden=(32,), critic_hidden=(32,)))


def _params(trainer: Trainer) -> list[torch.Tensor]:
    out = [p.detach().clone() for p in trainer.ppo.policy.parameters()]
    if trainer.prior is not None:
        for term in trainer.prior.terms:
            out += [p.detach().clone() for p in term.disc.parameters()]
    return out


@pytest.mark.parametrize("preset", ["walk", "walk-heading-adaptive-hierarchical", "walk-tracking",
                                    "walk-add", "walk-heading-normadv",
                                    "walk+ema+style-termination"])
def test_resume_is_bit_identical(walk_library, tmp_path: Path, preset: str) -> None:
    name, *extras = preset.split("+")
    cfg = _small(preset_config(name))
    if extras:  # the moving average and the low-style counters are part of the state too
        # an untrained discriminator's BCE reward is about 2 log 2 = 1.39: some episodes end
        cfg = replace(cfg, policy_ema=0.9, style_termination=1.39, style_termination_steps=2)
    straight = Trainer(cfg, walk_library)
    for _ in range(4):
        straight.iterate()

    first = Trainer(cfg, walk_library)
    for _ in range(2):
        first.iterate()
    torch.save({"trainer": first.state_dict()}, tmp_path / "last.pt")
    resumed = Trainer(cfg, walk_library)
    resumed.load_state_dict(torch.load(tmp_path / "last.pt", weights_only=True)["trainer"])
    for _ in range(2):
        resumed.iterate()

    assert resumed.samples == straight.samples
    assert not extras or 0 < straight._style_cuts == resumed._style_cuts
    for a, b in zip(_params(straight), _params(resumed), strict=True):
        assert torch.equal(a, b)
    # every tensor of the state: networks, normalisers, optimisers, replay buffers, worlds,
    # generators, weighting
    _same(straight.state_dict(), resumed.state_dict(), preset)


def test_normadv_trains_two_value_heads_and_its_checkpoint_evaluates(walk_library,
                                                                     tmp_path: Path) -> None:
    from motionprior.train.run import run_training

    cfg = replace(_small(preset_config("walk-heading-normadv")), max_samples=8 * 8 * 3,
                  eval_every=0, checkpoint_every=1)
    trainer = Trainer(cfg, walk_library)
    assert trainer.ppo.storage.rewards.shape == (8, 8, 2)
    assert trainer.ppo.channel_weights.tolist() == [0.5, 0.5]
    m = trainer.iterate()
    assert {"ppo/value_loss/0", "ppo/value_loss/1", "ppo/explained_var/0",
            "ppo/explained_var/1"} <= set(m)
    rewards = trainer.ppo.storage.rewards  # channel 0 holds r_G unweighted, channel 1 r_S
    assert torch.equal(rewards[..., 0], trainer._task_r)
    assert m["reward/style"] == pytest.approx(float(rewards[..., 1].mean()), rel=1e-5)
    assert run_training(cfg, tmp_path / "run", progress=False) == 0
    ev, _ = evaluate_checkpoint(tmp_path / "run", 2, 0.5, (), None)
    assert ev["episodes"] == 2 and 0.0 < ev["episode_length_s"] <= 0.5
    assert ev["dtw_pose_error_m"] > 0.01  # an untrained policy is far from the walk
    # the heading task's errors: an untrained policy barely moves toward 0.8-1.3 m/s targets
    # (the direction error's values are checked by hand in test_env)
    assert 0.3 < ev["heading_speed_error_mps"] < 2.0
    # evaluated again walking: from the same starts, at the training clip's mean speed
    walking = ev["walking"]
    assert ev["evaluator"] == 2
    assert walking["speed_mps"] == pytest.approx(walk_library.motions[0].mean_root_speed)
    assert walking["episodes"] == 2 and 0.0 <= walking["fall_rate"] <= 1.0
    assert walking["dtw_local_pose_error_m"] != ev["dtw_local_pose_error_m"]


@pytest.mark.slow
def test_toy_amp_learns_demo_velocity() -> None:
    """PPO driven only by a discriminator learns the demo transitions x' = x + (0.5, 0).

    A point moves by its action; the demo moves right at 0.5 per step. A random (zero-mean)
    policy scores a mean step far from the demo's; after a few seconds of AMP it matches."""
    g = torch.Generator().manual_seed(0)
    torch.manual_seed(0)
    n, steps = 64, 8
    ppo = PPO(PPOConfig(init_std=0.3, learning_rate=1e-3, actor_hidden=(32,),
                        critic_hidden=(32,), bound_loss_coef=0.0), 2, 2, n, steps,
              generator=torch.Generator().manual_seed(1))
    term = StyleTerm.build("amp", 4, 1.0, DiscriminatorConfig(hidden=(32,), batch_size=256,
                                                                lr=1e-3, loss="bce",
                                                                replay_size=2048))
    prior = AdversarialPrior([term])
    demo_step = torch.tensor([0.5, 0.0])

    def data(k: int) -> list[torch.Tensor]:
        x = torch.randn(k, 2, generator=g)
        return [torch.cat([x, x + demo_step], -1)]

    def mean_step() -> torch.Tensor:
        return ppo.act_inference(torch.randn(512, 2, generator=g)).mean(0)

    before = mean_step()
    for _ in range(100):
        obs = torch.randn(n, 2, generator=g)
        trans = []
        for _ in range(steps):
            a = ppo.act(obs)
            nxt = obs + a
            trans.append(torch.cat([obs, nxt], -1))
            r, _ = prior.reward([trans[-1]])
            ppo.process_env_step(r, torch.ones(n, dtype=torch.bool),
                                 torch.zeros(n, dtype=torch.bool), None)
            obs = torch.randn(n, 2, generator=g)
        ppo.compute_returns(obs)
        ppo.update()
        prior.observe_policy([torch.cat(trans)])
        prior.update(data, 4, g)
    after = mean_step()
    assert torch.linalg.norm(before - demo_step) > 0.4
    assert torch.linalg.norm(after - demo_step) < 0.15


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(CLI + args, cwd=cwd, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_cli_train_resume_eval(tmp_path: Path) -> None:
    run = tmp_path / "run"
    small = ["--env.num-envs", "32", "--num-steps", "16", "--eval-every", "4",
             "--eval-episodes", "2", "--eval-seconds", "1", "--no-progress",
             "--disc.batch-size", "64", "--env.nthread", "1"]
    p = _run(["train", "--preset", "walk", "--out", str(run), "--max-samples", "2048"] + small,
             tmp_path)
    assert p.returncode == 0, p.stderr
    assert (run / "config.yaml").exists() and (run / "last.pt").exists()
    lines = (run / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == 4
    # strict JSON: a run without a task has no task loss, written null (not a bare NaN)
    assert "NaN" not in "".join(lines) and json.loads(lines[0])["weighting/L_G"] is None
    first = json.loads(lines[-1])
    for key in ("episode_length", "reward/style", "disc/amp/d_data", "disc/amp/d_policy",
                "disc/amp/grad_penalty", "ppo/value_loss", "sps/total", "sps/physics",
                "eval/dtw_pose_error_m"):
        assert key in first
    state = torch.load(run / "last.pt", weights_only=True)
    assert state["trainer"]["samples"] == 2048

    # a resume continues the recorded config: a hand edit is refused, an override recorded
    original = (run / "config.yaml").read_text()
    (run / "config.yaml").write_text(original.replace("max_samples: 2048", "max_samples: 4096"))
    p = _run(["train", "--resume", str(run), "--no-progress"], tmp_path)
    assert p.returncode == 2 and "max_samples" in p.stderr and "--override" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    (run / "config.yaml").write_text(original)
    p = _run(["train", "--resume", str(run), "--no-progress", "--max-samples", "4096"],
             tmp_path)
    assert p.returncode == 2 and "--override" in p.stderr
    p = _run(["train", "--resume", str(run), "--no-progress", "--override",
              "max_samples=4096"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert torch.load(run / "last.pt", weights_only=True)["trainer"]["samples"] == 4096
    segments = json.loads((run / "provenance.json").read_text())["segments"]
    assert [(s["start_iteration"], s["end_iteration"]) for s in segments] == [(0, 4), (4, 8)]
    assert segments[0]["overrides"] == {} and segments[1]["overrides"] == {"max_samples": 4096}
    assert "max_samples: 4096" in (run / "config.yaml").read_text()

    p = _run(["eval", str(run), "--episodes", "2", "--seconds", "1"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert "dtw_pose_error_m" in p.stdout
    # a folder means its best.pt, from whichever periodic evaluation scored best: 4 or 8 by
    # the CPU (the two 2-episode, 1 s scores are near ties; Intel and AMD kernels differ)
    result = json.loads((run / "best_eval.json").read_text())
    assert result["episodes"] == 2 and result["eval_seed"] == 1234
    best_iteration = torch.load(run / "best.pt", weights_only=True)["trainer"]["iteration"]
    assert result["selection_seed"] == 100 and result["iteration"] == best_iteration
    assert best_iteration in (4, 8)
    # saved in the first segment (0 to 4) or in the resumed one (4 to 8)
    assert len(result["provenance"]["segments"]) == (1 if best_iteration == 4 else 2)

    # the slim export evaluates to the same numbers as the full checkpoint
    export_policy(run / "last.pt", tmp_path / "slim" / "policy.pt")
    assert (tmp_path / "slim" / "policy.pt").stat().st_size < (run / "last.pt").stat().st_size
    full, _ = evaluate_checkpoint(run / "last.pt", 2, 1.0, (), tmp_path / "a.json")
    assert full["iteration"] == 8
    assert full["provenance"]["segments"][1]["overrides"] == {"max_samples": 4096}
    slim, _ = evaluate_checkpoint(tmp_path / "slim", 2, 1.0, (), tmp_path / "b.json")
    assert full["dtw_pose_error_m"] == slim["dtw_pose_error_m"]

    # a BVH reference loads as training data does: the walk written as humanoid28 BVH (a
    # format without loops) scores what the walk played once scores, to the file's 6 decimals
    from motionprior.motion import bvh_humanoid28
    from motionprior.motion.bvh import format_bvh
    from motionprior.motion.io import load_motion, reference_name
    from motionprior.motion.npz import save_npz

    walk = load_motion("walk")
    once = save_npz(replace(walk, loop=False), tmp_path / "walk_once.npz")
    bvh = tmp_path / "walk_copy.bvh"
    bvh.write_text(format_bvh(bvh_humanoid28.to_bvh(walk.root_pos, walk.root_quat,
                                                    walk.joint_pos, walk.fps)))
    refs, _ = evaluate_checkpoint(tmp_path / "slim", 2, 1.0, (str(once), str(bvh)), None)
    copy = refs[f"dtw_local_pose_error_m/{reference_name(bvh)}"]
    assert copy == pytest.approx(refs[f"dtw_local_pose_error_m/{reference_name(once)}"],
                                 abs=1e-4)
    assert copy > 0.01


def test_adaptive_without_task_is_refused(tmp_path: Path) -> None:
    p = _run(["train", "--preset", "walk", "--weighting.rule", "adaptive", "--out",
              str(tmp_path / "x")], tmp_path)
    assert p.returncode == 2
    assert "needs a task reward" in p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "x").exists()


def test_unknown_preset_and_bad_motion(tmp_path: Path) -> None:
    p = _run(["train", "--preset", "fly"], tmp_path)
    assert p.returncode == 2 and "unknown preset" in p.stderr
    p = _run(["train", "--motion", str(tmp_path / "nope.txt"), "--out", str(tmp_path / "y")],
             tmp_path)
    assert p.returncode == 2 and "nope.txt" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "y").exists()


def test_presets_cover_variants() -> None:
    assert preset_config("walk").env.task.name == "none"
    assert preset_config("walk-heading").weighting.w_task == 0.5
    h = preset_config("walk-heading-adaptive-hierarchical")
    assert h.variant == "hierarchical" and h.weighting.rule == "adaptive"
    assert preset_config("walk-tracking").reward == "tracking"
    assert preset_config("walk-heading-normadv").weighting.rule == "normadv"
    # every preset is listed in `train --help`, from the table itself
    from motionprior.train.presets import PRESETS

    p = subprocess.run([*CLI, "train", "--help"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0
    listed = [line.split(":")[0].strip() for line in p.stdout.split("Presets:")[1]
              .splitlines()[1:len(PRESETS) + 1]]
    assert listed == list(PRESETS) and "walk-heading-normadv" in listed


TIMING = ("wall_s", "sps/", "time/")


def _same(a, b, where="") -> None:
    """Recursive exact equality of checkpoint contents (tensors bit for bit)."""
    if isinstance(a, dict):
        assert sorted(a) == sorted(b), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    else:
        assert a == b or (a != a and b != b), where


def _untimed(path: Path) -> list[dict]:
    rows = [json.loads(x) for x in path.read_text().splitlines()]
    return [{k: v for k, v in r.items() if not k.startswith(TIMING)} for r in rows]


@pytest.mark.slow
def test_kill_9_then_resume_equals_an_uninterrupted_run(tmp_path: Path) -> None:
    import signal
    import time

    args = ["train", "--preset", "walk", "--max-samples", str(12 * 32 * 16),
            "--env.num-envs", "32", "--num-steps", "16", "--eval-every", "2",
            "--eval-episodes", "2", "--eval-seconds", "2", "--checkpoint-every", "3",
            "--no-progress", "--disc.batch-size", "64", "--env.nthread", "1",
            "--torch-threads", "1"]
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    assert _run(args + ["--out", str(straight)], tmp_path).returncode == 0
    proc = subprocess.Popen(CLI + args + ["--out", str(killed)], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = killed / "metrics.jsonl"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if log.exists() and len(log.read_text().splitlines()) >= 8:
            proc.send_signal(signal.SIGKILL)  # past the checkpoint at iteration 6
            break
        time.sleep(0.02)
    assert proc.wait(60) == -signal.SIGKILL, "the run ended before it could be killed"
    p = _run(["train", "--resume", str(killed), "--no-progress"], tmp_path)
    assert p.returncode == 0, p.stderr
    for name in ("last.pt", "best.pt"):
        a = torch.load(straight / name, weights_only=True)
        b = torch.load(killed / name, weights_only=True)
        _same(a["trainer"], b["trainer"], name)
        assert a["best"] == b["best"]
    assert _untimed(straight / "metrics.jsonl") == _untimed(killed / "metrics.jsonl")
    segments = json.loads((killed / "provenance.json").read_text())["segments"]
    assert [s["start_iteration"] for s in segments] == [0, 6]
    assert segments[-1]["end_iteration"] == 12


def test_config_file_with_a_renamed_key_is_refused(tmp_path: Path) -> None:
    from motionprior.train.config import config_to_yaml

    good = config_to_yaml(_small(preset_config("walk")))
    bad = tmp_path / "old.yaml"
    bad.write_text(good.replace("  steps_per_iter: 2", "  disc_steps: 10"))
    p = _run(["train", "--config", str(bad), "--out", str(tmp_path / "x")], tmp_path)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip() == (f"error: {bad}: unknown key disc.disc_steps (did you mean "
                                "disc.steps_per_iter?)")
    assert not (tmp_path / "x").exists()
    typo = tmp_path / "typo.yaml"
    typo.write_text(good.replace("num_envs: 8", "num_envs: eight"))
    p = _run(["train", "--config", str(typo), "--out", str(tmp_path / "y")], tmp_path)
    assert p.returncode == 2 and "env.num_envs must be an integer" in p.stderr
    ok = tmp_path / "ok.yaml"
    budget = f"max_samples: {preset_config('walk').max_samples}"
    assert budget in good  # else the run below would train the preset's whole budget
    ok.write_text(good.replace(budget, "max_samples: 128"))
    p = _run(["train", "--config", str(ok), "--out", str(tmp_path / "z"), "--eval-every",
              "0", "--no-progress"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert "max_samples: 128" in (tmp_path / "z" / "config.yaml").read_text()


def test_the_old_shipped_configs_stale_key_is_named_with_its_successor() -> None:
    from motionprior.train.config import ConfigError, config_from_yaml, config_to_yaml

    text = config_to_yaml(preset_config("walk")).replace("seed: 0\n", "seed: 0\ndisc_steps: 2\n")
    with pytest.raises(ConfigError) as err:
        config_from_yaml(text, "config.yaml")
    assert str(err.value) == ("config.yaml: unknown key disc_steps (did you mean "
                              "disc.steps_per_iter?)")


@pytest.mark.slow
def test_stop_at_dtw_ends_the_run_at_the_first_qualifying_evaluation(tmp_path: Path) -> None:
    from motionprior.train.run import run_training

    base = replace(_small(preset_config("walk")), max_samples=8 * 8 * 4, eval_every=1,
                   eval_episodes=2, eval_seconds=0.2, checkpoint_every=1)
    # any DTW qualifies (10 m), and 0.2 s episodes from the reference do not fall
    assert run_training(replace(base, stop_at_dtw=10.0), tmp_path / "stop", False) == 0
    rows = (tmp_path / "stop" / "metrics.jsonl").read_text().splitlines()
    assert len(rows) == 1 and json.loads(rows[0])["eval/fall_rate"] == 0.0
    state = torch.load(tmp_path / "stop" / "last.pt", weights_only=True)
    assert state["trainer"]["iteration"] == 1
    # no threshold, or one no evaluation meets (1 micrometre): the whole budget
    for name, stop in (("never", 0.0), ("unmet", 1e-6)):
        run_training(replace(base, stop_at_dtw=stop), tmp_path / name, False)
        assert len((tmp_path / name / "metrics.jsonl").read_text().splitlines()) == 4


def test_final_policies_are_kept_evenly_over_the_budgets_last_span(walk_library,
                                                                   tmp_path: Path) -> None:
    from motionprior.train.run import final_marks, final_policies, run_training

    # 8 worlds x 8 steps = 64 samples an iteration; 10 iterations; the last 40 % in 3 policies
    cfg = replace(_small(preset_config("walk")), max_samples=640, eval_every=0,
                  final_checkpoints=3, final_span=0.4)
    assert final_marks(cfg) == [384, 512]
    assert run_training(cfg, tmp_path / "run", progress=False) == 0
    kept = final_policies(tmp_path / "run")
    samples = [load_checkpoint(p)["trainer"]["samples"] for p in kept]
    assert samples == [384, 512, 640]
    last = deployed_weights(load_checkpoint(tmp_path / "run" / "last.pt"))  # the average
    final = load_checkpoint(kept[-1])
    assert final["format"] == "motionprior-policy"
    assert cfg.policy_ema and "ema" in load_checkpoint(tmp_path / "run" / "last.pt")["trainer"]
    for k, v in last.items():
        assert torch.equal(v, final["trainer"]["ppo"]["policy"][k])
    assert final_marks(replace(cfg, final_checkpoints=1)) == []


def test_trainer_buffers_live_on_its_device(walk_library, device: str) -> None:
    # on CUDA the env's masks and the discriminator inputs meet the learner there
    cfg = replace(_small(preset_config("walk-heading-hierarchical")), device=device,
                  max_samples=64)
    trainer = Trainer(cfg, walk_library)
    for buf in (trainer._states, trainer._valid, trainer._task_r, trainer._track_r,
                trainer._ep_steps):
        assert buf.device.type == device
    m = trainer.iterate()
    assert math.isfinite(m["reward/style"]) and trainer.samples == 64


@pytest.mark.slow
def test_training_on_a_capture_warns_of_its_health_and_grounds_it(tmp_path: Path) -> None:
    from motionprior.motion import bvh_humanoid28
    from motionprior.motion.bvh import format_bvh
    from motionprior.motion.io import load_motion

    walk = load_motion("walk")
    sunk = walk.root_pos - [0.0, 0.0, 0.05]  # the capture's feet 5 cm below the floor
    bvh = tmp_path / "sunk.bvh"
    bvh.write_text(format_bvh(bvh_humanoid28.to_bvh(sunk, walk.root_quat, walk.joint_pos,
                                                    walk.fps)))
    tiny = ["--max-samples", "128", "--env.num-envs", "8", "--num-steps", "16", "--eval-every",
            "0", "--no-progress", "--env.nthread", "1", "--disc.batch-size", "32"]
    p = _run(["train", "--motion", str(bvh), "--out", str(tmp_path / "a"), *tiny], tmp_path)
    assert p.returncode == 0, p.stderr
    assert f"warning: {bvh}: lowest foot point -0.0" in p.stderr and "--ground" in p.stderr
    p = _run(["train", "--motion", str(bvh), "--ground", "clip", "--out", str(tmp_path / "b"),
              *tiny], tmp_path)
    assert p.returncode == 0, p.stderr
    assert "lowest foot point" not in p.stderr  # grounded before training
    assert "ground: clip" in (tmp_path / "b" / "config.yaml").read_text()
    p = _run(["train", "--ground", "clip", "--out", str(tmp_path / "c"), *tiny], tmp_path)
    assert p.returncode == 2 and "--ground is for your own clip files" in p.stderr
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("style_cut", [0.0, 1e9])
def test_policy_inputs_from_per_state_features_equal_featurised_windows(walk_library,
                                                                        style_cut) -> None:
    # each state featurised once (and the reset worlds' new history) gives exactly what
    # featurising every step's whole window gives, resets included (also those of style
    # termination, which the env does not see: every 5th step with the 1e9 threshold)
    cfg = replace(_small(preset_config("walk-heading-hierarchical")), num_steps=24,
                  style_termination=style_cut, style_termination_steps=5)
    trainer = Trainer(cfg, walk_library)
    windows, dones, step = [], [], trainer.env.step

    def recording(actions):
        out = step(actions)
        windows.append(out[4]["window"].clone())
        dones.append(out[2] | out[3])
        return out

    trainer.env.step = recording
    trainer.iterate()
    # resets happened: early falls of an untrained policy, or the style terminations
    assert any(d.any() for d in dones) or trainer._style_cuts == 4 * 8
    for k, s in enumerate(trainer.inputs):
        for t, w in enumerate(windows):
            assert torch.equal(trainer._inputs[k][t], s(w)), (s.name, t)


def test_a_config_of_a_newer_schema_is_refused_in_one_line(tmp_path: Path) -> None:
    from motionprior.train.config import config_to_yaml

    text = config_to_yaml(preset_config("walk"))
    assert "schema: 2" in text
    path = tmp_path / "new.yaml"
    path.write_text(text.replace("schema: 2", "schema: 3"))
    p = _run(["train", "--config", str(path), "--out", str(tmp_path / "run")], tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert str(path) in p.stderr and "config schema 3 is not one this motionprior reads" in \
        p.stderr
    assert not (tmp_path / "run").exists()


def test_policy_ema_is_the_deployed_policy_everywhere(walk_library, tmp_path: Path) -> None:
    from motionprior.train.checkpoint import policy_from_checkpoint
    from motionprior.train.run import final_policies, run_training

    decay = 0.5
    cfg = replace(_small(preset_config("walk")), policy_ema=decay)
    trainer = Trainer(cfg, walk_library)
    trained = []
    for _ in range(3):
        trainer.iterate()
        trained.append([p.detach().clone() for p in trainer.ppo.policy.parameters()])
    # the average of the three updates' weights: w1, then w <- decay w + (1 - decay) w_k
    for k, p in enumerate(trainer.deployed_policy.parameters()):
        want = decay * (decay * trained[0][k] + (1 - decay) * trained[1][k]) + \
            (1 - decay) * trained[2][k]
        torch.testing.assert_close(p, want)
        assert not torch.equal(p, trained[2][k]) or trained[1][k].equal(trained[2][k])
    # the normaliser's statistics are averaged alongside
    assert not torch.equal(trainer.deployed_policy.obs_norm.mean, trainer.ppo.policy.obs_norm.mean)

    # a run: final slim policies, policy.pt and evaluation all hold the average
    run = tmp_path / "run"
    cfg = replace(cfg, max_samples=256, eval_every=2, eval_episodes=1, eval_seconds=0.5,
                  final_checkpoints=2, final_span=0.5)
    assert run_training(cfg, run, progress=False) == 0
    last = load_checkpoint(run / "last.pt")
    ema = last["trainer"]["ema"]["policy"]
    final = load_checkpoint(final_policies(run)[-1])["trainer"]["ppo"]["policy"]
    assert all(torch.equal(ema[k], final[k]) for k in ema)
    assert any(not torch.equal(ema[k], last["trainer"]["ppo"]["policy"][k]) for k in ema)
    loaded = policy_from_checkpoint(cfg, last)
    assert all(torch.equal(v, ema[k]) for k, v in loaded.state_dict().items())
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    scored = [r for r in rows if "eval/dtw_pose_error_m" in r]
    assert scored and all("eval_trained/dtw_pose_error_m" in r for r in scored)


def test_a_schema_1_config_keeps_the_values_it_was_trained_with() -> None:
    from motionprior.train.config import SCHEMA_1_VALUES, config_from_yaml, config_to_yaml

    text = config_to_yaml(replace(preset_config("walk"), policy_ema=0.9))
    new = config_from_yaml(text)
    assert new.policy_ema == 0.9 and new.schema == 2
    lines = [x for x in text.splitlines()
             if not x.startswith(("schema:", *(f"{k}:" for k in SCHEMA_1_VALUES)))]
    old = config_from_yaml("\n".join(lines))  # as written before schema 2: no such keys
    assert old.schema == 1 and old.policy_ema == SCHEMA_1_VALUES["policy_ema"] == 0.0
    # a schema-2 config without the key takes the current default
    assert config_from_yaml("\n".join(lines + ["schema: 2"])).policy_ema == \
        TrainConfig().policy_ema


def test_kl_annealing_over_the_budgets_end(walk_library) -> None:
    from motionprior.train.config import UNBOUNDED_SAMPLES
    from motionprior.train.trainer import kl_scale

    cfg = replace(preset_config("walk"), max_samples=1000, anneal_span=0.2, anneal_to=0.1)
    assert [kl_scale(cfg, s) for s in (0, 800, 900, 1000, 1200)] == pytest.approx(
        [1.0, 1.0, 0.55, 0.1, 0.1])
    assert kl_scale(replace(cfg, anneal_span=0.0), 1000) == 1.0
    assert kl_scale(replace(cfg, max_samples=UNBOUNDED_SAMPLES), 10**13) == 1.0
    # the schedule aims at the scaled target: a KL the full target accepts is too large
    trainer = Trainer(replace(_small(cfg), max_samples=64), walk_library)
    ppo = trainer.ppo
    lr = ppo.learning_rate
    ppo.kl_scale = 0.1
    ppo._adapt_learning_rate(0.5 * ppo.cfg.desired_kl)
    assert ppo.learning_rate == pytest.approx(lr / 1.5)
    m = trainer.iterate()  # 64 of 64 samples: past the whole span
    assert m["ppo/kl_scale"] == 1.0  # set from the samples before the iteration: 0
    m = trainer.iterate()
    assert m["ppo/kl_scale"] == pytest.approx(0.1)
    lrs = [g["lr"] for t in trainer.prior.terms for g in t.optimizer.param_groups]
    assert lrs == [cfg.disc.lr]  # the discriminator's is left alone unless asked
    disc = Trainer(replace(_small(cfg), max_samples=64, anneal_disc=True), walk_library)
    disc.iterate()
    disc.iterate()
    lrs = [g["lr"] for t in disc.prior.terms for g in t.optimizer.param_groups]
    assert lrs == [pytest.approx(0.1 * cfg.disc.lr)]
    with pytest.raises(ValueError, match="anneal"):
        replace(cfg, anneal_to=0.0)


def test_style_termination_ends_episodes_after_k_low_reward_steps(walk_library) -> None:
    base = _small(preset_config("walk"))
    env = replace(base.env, early_termination=False, termination_height=-1.0)
    # every reward is below a threshold of 1e9: every episode ends after its 3rd step
    cfg = replace(base, env=env, style_termination=1e9, style_termination_steps=3)
    trainer = Trainer(cfg, walk_library)
    m = trainer.iterate()
    assert m["episodes/style_terminations"] == 2 * 8  # steps 3 and 6 of 8, in 8 worlds
    assert torch.equal(trainer.env.steps, torch.full((8,), 2))
    assert trainer._episode_len and set(trainer._episode_len) == {3.0}
    never = Trainer(replace(cfg, style_termination=1e-30), walk_library)
    assert "episodes/style_terminations" in never.iterate()
    assert never._style_cuts == 0 and torch.equal(never.env.steps, torch.full((8,), 8))
    with pytest.raises(ValueError, match="style_termination"):
        replace(cfg, style_termination_steps=0)
