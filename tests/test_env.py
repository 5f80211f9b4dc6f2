"""ImitationEnv: shapes, resets, terminations, time-outs, bad states, task and tracking
rewards, a long random rollout, exact checkpoint round trip, action mapping; the bench CLI."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch

from motionprior.characters import humanoid28 as H
from motionprior.env import features as F
from motionprior.env.imitation import (
    EnvConfig,
    ImitationEnv,
)
from motionprior.env.tasks import HeadingTask, TaskConfig, heading_errors, heading_reward
from motionprior.motion import quat as Q
from motionprior.motion.io import load_motion
from motionprior.motion.library import MotionLibrary
from motionprior.sim.kinematics import motion_qpos, motion_qvel, with_kinematics

HEADING = TaskConfig(name="heading")


@pytest.fixture(scope="module")
def library() -> MotionLibrary:
    return MotionLibrary([with_kinematics(load_motion("walk"))])


def make_env(library: MotionLibrary, n: int = 4, seed: int = 0, **kw) -> ImitationEnv:
    return ImitationEnv(EnvConfig(num_envs=n, nthread=1, **kw), library, seed=seed)


def hold_actions(env: ImitationEnv) -> torch.Tensor:
    """Actions whose PD targets are the default pose (zero hinge angles)."""
    zero, one = env.targets(torch.zeros(1, 28))[0], env.targets(torch.ones(1, 28))[0]
    a = torch.as_tensor(-zero / (one - zero), dtype=torch.float32)
    return a.expand(env.num_envs, -1).clone()


def lying_qpos(env: ImitationEnv) -> np.ndarray:
    """Face down on the floor: pitched 90 degrees about y, root 0.1 m up."""
    q = env.model.qpos0.copy()
    q[2] = 0.1
    q[3:7] = [math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0]
    return q


def put(env: ImitationEnv, ids: list[int], qpos: np.ndarray) -> None:
    env.backend.set_state(np.array(ids), np.tile(qpos, (len(ids), 1)),
                          np.zeros((len(ids), env.model.nv)))


def test_reset_and_step_shapes_and_dtypes(library):
    env = make_env(library, n=5, history=3, tracking=True, task=HEADING)
    assert env.num_obs == 81 + 3 + 2 + 2 * 49 and env.num_actions == 28  # + phase, 2 frames
    obs = env.reset()
    assert obs.shape == (5, env.num_obs) and obs.dtype == torch.float32
    obs, rew, term, trunc, info = env.step(torch.zeros(5, 28))
    assert obs.shape == (5, env.num_obs) and obs.dtype == torch.float32
    assert rew.shape == (5,) and rew.dtype == torch.float32
    assert term.dtype == trunc.dtype == torch.bool and term.shape == trunc.shape == (5,)
    assert info["window"].shape == (5, 3, F.LAYOUT.dim) and info["window"].dtype == torch.float32
    assert info["final_obs"].shape == obs.shape
    assert info["valid"].dtype == torch.bool and info["valid"].shape == (5,)
    assert info["tracking_reward"].shape == (5,)
    assert info["body_pos"].shape == (5, 15, 3)
    assert isinstance(info["bad_states"], int)


def test_reset_touches_only_done_worlds(library):
    env = make_env(library, n=6, rsi_prob=0.5)
    env.reset()
    env.step(hold_actions(env))
    put(env, [2], lying_qpos(env))
    stepped = {}
    step = env.backend.step

    def spy(targets):
        step(targets)
        s = env.backend.state()
        stepped.update(qpos=s.qpos.copy(), qvel=s.qvel.copy())

    env.backend.step = spy
    _, _, term, trunc, _ = env.step(hold_actions(env))
    done = (term | trunc).numpy()
    assert done[2] and not done.all()
    s = env.backend.state()
    np.testing.assert_array_equal(s.qpos[~done], stepped["qpos"][~done])
    np.testing.assert_array_equal(s.qvel[~done], stepped["qvel"][~done])
    assert s.qpos[2, 2] > 0.5  # world 2 was reset, standing again
    assert env.steps[2] == 0 and torch.all(env.steps[torch.as_tensor(~done)] == 2)


def test_reference_and_default_resets(library):
    env = make_env(library, n=16, rsi_prob=1.0)
    env.reset()
    s = library.state(env.ref_clip, env.ref_time0)
    qpos, qvel = env.backend.state().qpos, env.backend.state().qvel
    np.testing.assert_allclose(qpos, motion_qpos(s["root_pos"], s["root_quat"], s["joint_pos"]),
                               atol=1e-12)
    np.testing.assert_allclose(qvel, motion_qvel(s["root_quat"], s["root_lin_vel"],
                                                 s["root_ang_vel"], s["joint_vel"]), atol=1e-12)
    env = make_env(library, n=16, rsi_prob=0.0)
    env.reset()
    s = library.state(env.ref_clip, env.ref_time0)
    qpos, qvel = env.backend.state().qpos, env.backend.state().qvel
    np.testing.assert_array_equal(qpos[:, 7:], 0.0)
    np.testing.assert_array_equal(qpos[:, 2], H.DEFAULT_ROOT_HEIGHT)
    np.testing.assert_allclose(qpos[:, :2], s["root_pos"][:, :2])
    # upright, facing the reference's heading
    np.testing.assert_allclose(Q.heading_angle(qpos[:, 3:7]), Q.heading_angle(s["root_quat"]),
                               atol=1e-9)
    np.testing.assert_allclose(Q.quat_rotate(qpos[:, 3:7], np.array([0, 0, 1.0])),
                               np.tile([0, 0, 1.0], (16, 1)), atol=1e-12)
    np.testing.assert_array_equal(qvel, 0.0)


def test_termination_on_non_foot_ground_contact(library):
    for early, expect in ((True, True), (False, False)):
        env = make_env(library, n=2, rsi_prob=0.0, termination_height=-1.0,
                       early_termination=early)
        env.reset()
        put(env, [0], lying_qpos(env))
        _, _, term, trunc, _ = env.step(hold_actions(env))
        assert term.tolist() == [expect, False] and not trunc.any()


def test_termination_below_height(library):
    env = make_env(library, n=2, rsi_prob=0.0, early_termination=False)
    env.reset()
    put(env, [0], lying_qpos(env))
    _, _, term, _, _ = env.step(hold_actions(env))
    assert term.tolist() == [True, False]


def test_time_outs_are_truncated_not_terminated(library):
    env = make_env(library, n=3, rsi_prob=0.0, episode_s=0.2)  # 6 policy steps
    env.reset()
    for i in range(1, 7):
        _, _, term, trunc, _ = env.step(hold_actions(env))
        assert not term.any()
        assert trunc.tolist() == [i == 6] * 3
    assert torch.all(env.steps == 0)


def test_bad_states_are_reset_counted_and_masked(library, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT here
    env = make_env(library, n=4, rsi_prob=0.0, task=HEADING)
    env.reset()
    env.step(hold_actions(env))
    rows = env.backend.get_rows()
    rows["qpos"][1, 2] = np.nan  # MuJoCo resets this world itself, with a warning
    rows["qvel"][2, 6:] = 1e6  # blows up in the step (MuJoCo's bad-qacc reset)
    rows["qvel"][3, 0] = 5e3  # finite, accepted by MuJoCo, above max_qvel
    env.backend.set_rows(rows)
    obs, rew, term, _, info = env.step(hold_actions(env))
    assert info["valid"].tolist() == [True, False, False, False]
    assert term[1:].all() and info["bad_states"] == 3 and env.bad_state_count == 3
    assert torch.all(rew[1:] == 0) and rew[0] > 0
    for x in (obs, rew, info["final_obs"], info["window"]):
        assert torch.isfinite(x).all()
    assert torch.all(env.steps[1:] == 0) and env.steps[0] == 2
    assert np.isfinite(env.backend.state().qpos).all()
    assert np.abs(env.backend.state().qvel).max() < 100
    _, _, _, _, info = env.step(hold_actions(env))  # nothing is counted twice
    assert info["bad_states"] == 0 and env.bad_state_count == 3 and info["valid"].all()


def test_heading_reward_on_hand_values():
    d = torch.tensor([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    v = torch.tensor([[0.5, 0.0, 0.0], [2.0, 0.3, 0.0], [0.0, 1.0, 0.0], [0.0, 1.2, 0.0],
                      [-1.0, 0.0, 5.0]])
    r = heading_reward(d, torch.ones(5), v)
    expect = [math.exp(-0.25 * 0.25), 1.0, math.exp(-0.25), 1.0, math.exp(-0.25 * 4)]
    assert torch.allclose(r, torch.tensor(expect))


def test_heading_observation_is_in_the_heading_frame():
    task = HeadingTask(TaskConfig(name="heading"), 2, torch.device("cpu"))
    task.angle[:] = torch.tensor([math.pi / 2, 0.0])
    task.speed[:] = torch.tensor([1.1, 0.9])
    yaw = torch.tensor([math.pi / 4, math.pi])  # character headings
    q = torch.stack([torch.cos(yaw / 2), 0 * yaw, 0 * yaw, torch.sin(yaw / 2)], -1)
    obs = task.observation(q)
    c = math.cos(math.pi / 4)
    assert torch.allclose(obs, torch.tensor([[c, c, 1.1], [-1.0, 0.0, 0.9]]), atol=1e-6)
    assert torch.allclose(task.direction, torch.tensor([[0.0, 1.0], [1.0, 0.0]]), atol=1e-7)


def test_env_observation_carries_the_task_observation(library):
    env = make_env(library, n=4, task=HEADING)
    obs = env.reset()
    state = env.sim_state()
    assert torch.equal(obs[:, :81], F.amp_features(state))
    assert torch.equal(obs[:, 81:], env.task.observation(state.root_quat))


def test_random_policy_10k_steps_stays_finite(library):
    env = make_env(library, n=64, seed=1, task=HEADING, history=3)
    obs = env.reset()
    g = torch.Generator().manual_seed(0)
    done_total = 0
    for _ in range(160):
        a = 1.5 * (2 * torch.rand(64, 28, generator=g) - 1)  # beyond [-1, 1]: clipped
        obs, rew, term, trunc, info = env.step(a)
        for x in (obs, rew, info["final_obs"], info["window"]):
            assert torch.isfinite(x).all()
        assert torch.all((rew >= 0) & (rew <= 1))
        done_total += int((term | trunc).sum())
    assert done_total > 64  # random actions fall: many resets happened
    assert np.isfinite(env.backend.state().qpos).all()


def _rollout(env: ImitationEnv, actions: list[torch.Tensor]) -> list[tuple]:
    out = []
    for a in actions:
        obs, rew, term, trunc, info = env.step(a)
        out.append((obs, rew, term, trunc, info["window"], info["final_obs"]))
    return out


def test_state_dict_round_trip_is_bit_identical(library):
    cfg = dict(n=8, rsi_prob=0.5, task=HEADING, history=3, episode_s=0.2)
    env = make_env(library, seed=5, **cfg)
    env.reset()
    g = torch.Generator().manual_seed(1)
    for _ in range(4):
        env.step(2 * torch.rand(8, 28, generator=g) - 1)
    state = copy.deepcopy(env.state_dict())
    actions = [2 * torch.rand(8, 28, generator=g) - 1 for _ in range(10)]  # 0.2 s episodes:
    first = _rollout(env, actions)  # time-outs and resets happen in these steps
    assert any(bool(r[3].any()) for r in first)
    other = make_env(library, seed=99, **cfg)
    other.reset()
    other.load_state_dict(state)
    for a, b in zip(first, _rollout(other, actions), strict=True):
        for x, y in zip(a, b, strict=True):
            assert torch.equal(x, y)
    assert other.bad_state_count == env.bad_state_count


def test_actions_map_to_pd_targets(library):
    env = make_env(library, n=3, action_scale=0.5)
    offset, scale = H.pd_offset_scale()
    a = torch.tensor([[0.0] * 28, [0.3] * 28, [-2.0] * 28])
    np.testing.assert_allclose(env.targets(a), offset + np.clip(a.numpy(), -1, 1) * 0.5 * scale)
    np.testing.assert_array_equal(env.targets(torch.full((1, 28), 7.0)),
                                  env.targets(torch.ones(1, 28)))
    env.reset()
    _, _, term, trunc, _ = env.step(a)
    ctrl = env.backend.get_rows()["ctrl"]
    kept = ~(term | trunc).numpy()
    np.testing.assert_allclose(ctrl[kept], env.targets(a)[kept])


def test_bench_env_prints_the_table(capsys):
    from motionprior.cli.main import main

    assert main(["bench", "env", "--sizes", "8", "--steps", "3", "--rounds", "1",
                 "--nthread", "1"]) == 0
    out = capsys.readouterr().out
    assert "physics-only" in out and "ratio" in out
    n, phys, full, ratio, verdict, share = next(
        line.split() for line in out.splitlines() if line.split()[:1] == ["8"])
    p, f = float(phys.replace(",", "")), float(full.replace(",", ""))
    assert 0 < float(share.rstrip("%")) <= 100
    assert p > 0 and f > 0 and float(ratio) == pytest.approx(f / p, abs=0.01)
    assert verdict in ("ok", "below")
    if abs(f / p - 0.8) > 0.01:  # the printed ratio is rounded
        assert verdict == ("ok" if f / p >= 0.8 else "below")


def test_bench_train_reports_both_rates_and_the_profile(capsys):
    from motionprior.cli.main import main

    threads = torch.get_num_threads()
    assert main(["bench", "train", "--preset", "walk-heading-hierarchical", "--num-envs", "8",
                 "--num-steps", "4", "--iterations", "2", "--nthread", "1",
                 "--torch-threads", "1", "--profile"]) == 0
    out = capsys.readouterr().out
    rates = {line.split()[0]: float(line.split()[-2].replace(",", ""))
             for line in out.splitlines() if line.strip().endswith("samples/s")}
    assert set(rates) == {"training", "physics"} and all(v > 0 for v in rates.values())
    assert "ratio" in out and "time shares" in out and "task=heading" in out
    # the profile: every stage, the evaluation spread over eval_every, shares summing to 1
    rows = [line.split() for line in out.splitlines()
            if line.strip().endswith("%") and line.startswith("  ") and "shares" not in line]
    names = [" ".join(r[:-2]) for r in rows]
    assert "PPO update" in names and "physics (simulator step)" in names
    assert any(n.startswith("periodic evaluation (1 per 25") for n in names)  # eval_every
    shares = [float(r[-1].rstrip("%")) for r in rows[:-1]]
    assert sum(shares) == pytest.approx(100, abs=0.6) and all(x > 0 for x in shares)
    ms = [float(r[-2]) for r in rows]
    assert sum(ms[:-1]) == pytest.approx(ms[-1], abs=0.2 * len(ms))
    assert "GFLOP of matmuls per iteration" in out  # the update's compute bound
    assert "networks (256, 128) x 4 epochs" in out
    assert torch.get_num_threads() == threads  # the bench leaves the process as it was
    assert main(["bench", "train", "--preset", "nope"]) == 2


def test_update_bound_counts_the_update_matmuls_by_hand(monkeypatch):
    from types import SimpleNamespace

    from motionprior.cli import bench_bound
    from motionprior.rl.networks import ActorCritic

    policy = ActorCritic(10, 3, actor_hidden=(8, 4), critic_hidden=(8, 4), num_values=2)
    trainer = SimpleNamespace(ppo=SimpleNamespace(policy=policy), device=torch.device("cpu"),
                              cfg=SimpleNamespace(num_steps=4, ppo=SimpleNamespace(num_epochs=3)),
                              env=SimpleNamespace(num_envs=2))
    # actor 10*8 + 8*4 + 4*3, critic 10*8 + 8*4 + 4*2 multiply-adds; x6 FLOP, 8 samples, 3 epochs
    assert bench_bound.update_flop(trainer) == 6 * (124 + 120) * 8 * 3
    assert bench_bound.matmul_rate(torch.device("cpu"), n=64, repeats=2) > 0
    monkeypatch.setattr(bench_bound, "matmul_rate", lambda device: 35136.0)  # 1 s of update
    b = bench_bound.update_bound(trainer, {"physics": 0.3, "env": 0.1, "ppo": 2.0}, 0.1)
    assert b["update_flops"] == pytest.approx(35136 / 2.0)
    assert b["update_s_at_matmul_rate"] == pytest.approx(1.0)
    assert b["ratio_at_matmul_rate"] == pytest.approx(0.1 * 2.4 / (0.4 + 1.0))
    assert b["ratio_without_update"] == pytest.approx(0.1 * 2.4 / 0.4)


def test_bench_physics_only_replays_the_env_targets():
    # the physics-only reference does exactly the env's physics: same start, same targets
    from motionprior.cli.bench_cmd import RecordedTargets

    lib = MotionLibrary([with_kinematics(load_motion("walk"))])
    env = ImitationEnv(EnvConfig(num_envs=4, nthread=1, early_termination=False,
                                 termination_height=-1.0), lib, seed=1)
    env.reset()
    g = torch.Generator().manual_seed(0)
    with RecordedTargets(env.backend) as rec:
        for _ in range(5):
            env.step(0.3 * (2 * torch.rand(4, env.num_actions, generator=g) - 1))
    after_env = env.backend.state().qpos.copy()
    assert len(rec.targets) == 5 and rec.inside > 0
    assert rec.replay_sps() > 0
    np.testing.assert_array_equal(env.backend.state().qpos, after_env)
    assert not np.array_equal(rec.rows["qpos"], after_env)  # the worlds did move


def test_heading_errors_by_hand():
    direction = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    speed = torch.tensor([1.0, 1.0, 0.8])
    vel = torch.tensor([[0.5, 0.5, 0.0], [-1.0, 0.0, 0.3], [0.0, 0.8, 0.0]])
    err = heading_errors(direction, speed, vel)
    torch.testing.assert_close(err, torch.tensor([[0.5, np.pi / 4], [2.0, np.pi],
                                                  [0.0, 0.0]]))


def test_walking_command_keeps_the_initial_facing_and_one_speed():
    from motionprior.env import rotations as R
    from motionprior.env.tasks import walking_command

    cfg = walking_command(TaskConfig(name="heading"), 0.99)
    task = HeadingTask(cfg, 3, torch.device("cpu"))
    g = torch.Generator().manual_seed(0)
    yaw = torch.tensor([0.3, -2.0, 1.5])
    quat = torch.stack([torch.cos(yaw / 2), 0 * yaw, 0 * yaw, torch.sin(yaw / 2)], -1)
    task.reset(torch.arange(3), quat, g)
    for _ in range(500):  # a heading task would have redrawn about 3 times per world
        task.step(g)
    torch.testing.assert_close(task.angle, R.heading(quat))
    torch.testing.assert_close(task.speed, torch.full((3,), 0.99))
    # the training task does turn
    turning = HeadingTask(TaskConfig(name="heading"), 3, torch.device("cpu"))
    turning.reset(torch.arange(3), quat, g)
    assert not torch.allclose(turning.angle, R.heading(quat))


def test_solver_settings_reach_the_model_and_playbacks_tell_them_apart():
    import mujoco

    from motionprior.sim.solver import SolverConfig, build_model, compare, pd_playback

    walk = with_kinematics(load_motion("walk"))
    today = build_model(1 / 120, SolverConfig())
    assert (today.opt.iterations, today.opt.ls_iterations, today.opt.tolerance) == (20, 10, 1e-8)
    pgs = build_model(1 / 120, SolverConfig(solver="pgs", cone="elliptic", iterations=7))
    assert pgs.opt.solver == mujoco.mjtSolver.mjSOL_PGS and pgs.opt.iterations == 7
    assert pgs.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    env = ImitationEnv(EnvConfig(num_envs=2, nthread=1, solver=SolverConfig(iterations=3)),
                       MotionLibrary([walk]))
    assert env.model.opt.iterations == 3
    a = pd_playback(today, walk, 4, 0.5, 30.0)
    assert a.body_pos.shape == (15, 4, 15, 3) and a.foot_contact.any()  # the feet do land
    same = compare(a, pd_playback(build_model(1 / 120, SolverConfig()), walk, 4, 0.5, 30.0))
    assert same == {"mean_body_m": 0.0, "max_body_m": 0.0, "contact_mismatch": 0.0}
    other = compare(a, pd_playback(pgs, walk, 4, 0.5, 30.0))
    assert other["mean_body_m"] > 1e-6
    with pytest.raises(ValueError, match="iterations"):
        SolverConfig(iterations=0)


def test_bench_physics_prints_every_candidate_against_today(capsys):
    from motionprior.cli.bench_physics import CANDIDATES
    from motionprior.cli.main import main

    assert main(["bench", "physics", "--clips", "walk", "--starts", "4", "--seconds", "1",
                 "--num-envs", "4", "--steps", "2", "--rounds", "1", "--nthread", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    rows = {name: line[len(name):].split() for name, _ in CANDIDATES
            for line in out if line.startswith(name)}
    assert list(rows) == [name for name, _ in CANDIDATES]
    today = rows[CANDIDATES[0][0]]
    assert today[1] == "1.00" and today[2] == "0.000" and today[-1] == "yes"
    # two Newton iterations leave the solve unconverged: bodies off by centimetres
    two = rows["newton, 2 it., 4 ls it., tol 1e-6"]
    assert two[-1] == "no" and float(two[2]) > 1.0


def test_bench_train_ranks_refuse_a_split_that_does_not_divide(capsys):
    import os

    from motionprior.cli.main import main

    if len(os.sched_getaffinity(0)) != 2:
        pytest.skip("written for 2 usable cores (CI's)")
    assert main(["bench", "train", "--nproc", "3"]) == 2  # 3 does not divide 2 cores
    assert main(["bench", "train", "--nproc", "2", "--num-envs", "7"]) == 2  # nor 7 worlds
    err = capsys.readouterr().err
    assert "--nproc 3" in err and "--nproc 2" in err


@pytest.mark.slow
def test_bench_train_ranks_split_the_worlds(capsys):
    import os

    from motionprior.cli.main import main

    if len(os.sched_getaffinity(0)) % 2:
        pytest.skip("needs an even number of usable cores")
    # a tuple option reaches the ranks as its elements (tyro could not read "(16, 8)")
    assert main(["bench", "train", "--nproc", "1", "2", "--num-envs", "8", "--num-steps", "4",
                 "--iterations", "1", "--hidden", "16", "8"]) == 0
    out = capsys.readouterr().out
    assert "N=8 worlds split over the ranks" in out
    ranks = [r for r in map(str.split, out.splitlines()) if len(r) == 6 and r[0] in "12"]
    assert [r[0] for r in ranks] == ["1", "2"] and float(ranks[0][-1]) == 1.0


@pytest.mark.parametrize("tracking", [False, True])
def test_reset_worlds_observations_are_the_full_observations_rows(library, tracking) -> None:
    # end_episodes observes only the reset worlds: their rows must be what observing every
    # world gives (task targets, tracked reference and anchors included)
    env = ImitationEnv(EnvConfig(num_envs=12, nthread=1, tracking=tracking,
                                 task=TaskConfig(name="heading")), library, seed=3)
    obs = env.reset()
    for _ in range(5):
        obs, *_ = env.step(0.3 * torch.randn(12, 28, generator=torch.Generator().manual_seed(1)))
    ids = np.array([2, 7, 11])
    new = env.end_episodes(ids, obs)
    full = env._observation(env.sim_state())
    assert torch.equal(new[ids], full[ids])
    keep = np.setdiff1d(np.arange(12), ids)
    assert torch.equal(new[keep], obs[keep]) and not torch.equal(new[ids], obs[ids])


def test_the_cli_sets_openmp_threads_to_sleep_before_torch_loads():
    """`OMP_WAIT_POLICY` only counts if set before torch (libgomp) loads: the CLI's main sets
    it and imports torch lazily; a policy the user set is kept."""
    import os
    import subprocess
    import sys

    code = ("import sys; from motionprior.cli.main import main; "
            "assert 'torch' not in sys.modules, 'torch loaded before main ran'; "
            "main(['--help']); import os; print(os.environ['OMP_WAIT_POLICY'])")
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    for given, expected in ((None, "PASSIVE"), ("ACTIVE", "ACTIVE")):
        run_env = env if given is None else {**env, "OMP_WAIT_POLICY": given}
        out = subprocess.run([sys.executable, "-c", code], env=run_env, capture_output=True,
                             text=True, check=True).stdout
        assert out.strip().splitlines()[-1] == expected


def test_bench_train_measures_a_smaller_network(capsys, tmp_path):
    import json

    from motionprior.cli.main import main

    out = tmp_path / "b.json"
    assert main(["bench", "train", "--preset", "walk", "--num-envs", "8", "--num-steps", "4",
                 "--iterations", "1", "--nthread", "1", "--torch-threads", "1", "--profile",
                 "--hidden", "16", "8", "--num-epochs", "1", "--json-out", str(out)]) == 0
    assert "networks (16, 8) x 1 epochs" in capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["hidden"] == [16, 8] and d["num_epochs"] == 1
    # one epoch over 32 samples of actor (81-16-8-28) and critic (81-16-8-1) matmuls: the
    # walk preset observes 81 numbers and drives 28 hinges
    macs = 81 * 16 + 16 * 8 + 8 * 28 + 81 * 16 + 16 * 8 + 8 * 1
    assert d["update_flop"] == 6 * macs * 32
    assert d["ratio_without_update"] > d["ratio_at_matmul_rate"] > 0
