"""The Tracking baseline: DeepMimic reward, re-anchoring per cycle, observation, termination."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest
import torch

from motionprior.characters import humanoid28
from motionprior.env import features as F
from motionprior.env import rewards as Rw
from motionprior.env import rotations as R
from motionprior.env.imitation import EnvConfig, ImitationEnv, reference_state
from motionprior.env.rewards import centre_of_mass, rotation_angle, tracking_reward
from motionprior.env.tracking import ReferenceTracker, frame_dim, relative_frame, shifted
from motionprior.motion.io import load_motion
from motionprior.motion.library import MotionLibrary
from motionprior.sim.kinematics import motion_qpos, motion_qvel, with_kinematics


@pytest.fixture(scope="module")
def library() -> MotionLibrary:
    return MotionLibrary([with_kinematics(load_motion("walk"))])


def _raw(library: MotionLibrary, times: np.ndarray) -> tuple[F.KinState, torch.Tensor]:
    s = reference_state(library, np.zeros(len(times), dtype=np.int64), times)
    return F.KinState.from_motion_state(s), torch.as_tensor(s["body_pos"], dtype=torch.float32)


def _env(library: MotionLibrary, n: int, **kw) -> ImitationEnv:
    return ImitationEnv(EnvConfig(num_envs=n, nthread=1, tracking=True, rsi_prob=1.0, **kw),
                        library)


def test_reward_is_one_on_the_reference_and_each_term_responds(library):
    env = _env(library, 32)
    times = np.linspace(0.0, 2.0 * library.durations[0], 32)
    s = reference_state(library, np.zeros(32, dtype=np.int64), times)
    env.backend.set_state(np.arange(32), motion_qpos(s["root_pos"], s["root_quat"],
                                                     s["joint_pos"]),
                          motion_qvel(s["root_quat"], s["root_lin_vel"], s["root_ang_vel"],
                                      s["joint_vel"]))
    sim, ref = env.sim_state(), F.KinState.from_motion_state(s)
    m = env.tracking._masses
    bodies = torch.from_numpy(env.backend.state().xpos.astype(np.float32))
    ref_bodies = torch.as_tensor(s["body_pos"], dtype=torch.float32)
    torch.testing.assert_close(bodies, ref_bodies, atol=1e-5, rtol=0)
    torch.testing.assert_close(centre_of_mass(bodies, m), centre_of_mass(ref_bodies, m))
    v = torch.zeros(32, 3)

    def reward(st: F.KinState = sim, cv: torch.Tensor = v):
        return tracking_reward(st, ref, cv, v)

    torch.testing.assert_close(reward(), torch.ones(32), atol=1e-5, rtol=0)
    # each term at DeepMimic's code weights: a large error in one removes exactly its weight
    for field, delta, weight in (("joint_pos", 1.5, 0.5), ("joint_vel", 30.0, 0.05),
                                 ("root_lin_vel", 100.0, 0.2)):
        off = copy.copy(sim)
        setattr(off, field, getattr(sim, field) + delta)
        torch.testing.assert_close(reward(off), torch.full((32,), 1.0 - weight), atol=1e-3,
                                   rtol=0, msg=field)
    feet = copy.copy(sim)
    feet.key_pos = sim.key_pos.clone()
    feet.key_pos[:, humanoid28.KEY_BODIES.index("left_foot"), 2] += 0.1  # 10 cm higher
    torch.testing.assert_close(reward(feet), torch.full((32,), 0.85 + 0.15 * np.exp(-0.1)))
    cv = torch.tensor([[1.0, 0.0, 0.0]]).expand(32, 3)  # centre of mass 1 m/s off
    torch.testing.assert_close(reward(cv=cv), torch.full((32,), 0.9 + 0.1 * np.exp(-1.0)))
    # pose: the weighted mean of squared joint angles; the left knee (weight 0.3 / 4.8) 0.4
    # rad off gives exp(-2 * 0.0625 * 0.16)
    knee = copy.copy(sim)
    knee.joint_pos = sim.joint_pos.clone()
    knee.joint_pos[:, humanoid28.dof_slices()["left_knee"]] += 0.4
    torch.testing.assert_close(reward(knee), torch.full((32,), 0.5 + 0.5 * np.exp(-0.02)))
    turned = copy.copy(sim)  # root turned by 0.3 rad
    turned.root_quat = R.quat_mul(R.yaw_quat(torch.full((32,), 0.3)), sim.root_quat)
    torch.testing.assert_close(rotation_angle(turned.root_quat, sim.root_quat),
                               torch.full((32,), 0.3))


def test_joint_rotations_compose_a_ball_joints_hinges_as_the_simulator_does(library):
    """A ball joint's rotation from its three hinges equals the body's orientation relative to
    its parent in MuJoCo (chest: torso relative to pelvis)."""
    env = _env(library, 5)
    env.reset()
    s = env.backend.state()
    data = mujoco.MjData(env.model)
    sim = env.sim_state()
    q = Rw.joint_rotations(sim.joint_pos)
    chest = list(humanoid28.dof_slices()).index("chest")
    for i in range(5):
        data.qpos[:] = s.qpos[i]
        mujoco.mj_kinematics(env.model, data)
        torso, pelvis = (humanoid28.BODY_NAMES.index(b) + 1 for b in ("torso", "pelvis"))
        rel = R.quat_mul(R.quat_conjugate(torch.tensor(data.xquat[pelvis])),
                         torch.tensor(data.xquat[torso]))
        assert float(rotation_angle(q[i, chest].double(), rel)) < 1e-5


def _turned(state, yaw: torch.Tensor, shift: torch.Tensor):
    """`state` rotated by `yaw` (N,) about the vertical through the origin, then shifted."""
    q = R.yaw_quat(yaw)

    def rot(p: torch.Tensor) -> torch.Tensor:  # (N, K, 3)
        return R.quat_rotate(q[:, None].expand(-1, p.shape[1], -1), p)

    out = F.KinState(rot(state.root_pos[:, None])[:, 0], R.quat_mul(q, state.root_quat),
                     R.quat_rotate(q, state.root_lin_vel), R.quat_rotate(q, state.root_ang_vel),
                     state.joint_pos, state.joint_vel, rot(state.key_pos))
    return shifted(out, shift)


def test_centre_of_mass_velocity_is_the_finite_difference_without_the_anchor_shift(library):
    tracker = ReferenceTracker(library, 2, torch.device("cpu"))
    tracker.reset(np.arange(2), np.zeros(2, dtype=np.int64), np.zeros(2))
    tracker.start_com(np.arange(2), torch.zeros(2, 3), torch.zeros(2, 3))
    tracker.shift[1] = torch.tensor([3.0, -2.0])  # world 1 re-anchored since: not a motion
    step = torch.tensor([[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    vel, ref_vel = tracker.com_velocities(step, step, 0.1)
    torch.testing.assert_close(vel, torch.tensor([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    torch.testing.assert_close(ref_vel, torch.tensor([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    vel, _ = tracker.com_velocities(step, step, 0.1)  # standing still since
    torch.testing.assert_close(vel, torch.zeros(2, 3))


def test_reanchor_moves_only_worlds_entering_a_new_cycle(library):
    dur = float(library.durations[0])
    tracker = ReferenceTracker(library, 3, torch.device("cpu"))
    clips = np.zeros(3, dtype=np.int64)
    tracker.reset(np.arange(3), clips, np.array([0.1, 0.2, 0.5]))
    times = np.array([dur + 0.05, 0.9, 0.6])  # world 0 enters cycle 1
    raw, bodies = _raw(library, times)
    yaw, shift = torch.tensor([0.4, -0.3, 0.2]), torch.tensor([[0.5, -0.2], [1.0, 1.0],
                                                               [-1.0, 0.3]])
    sim = _turned(raw, yaw, shift)  # the character: turned and displaced
    assert list(tracker.reanchor(sim, raw, clips, times)) == [0]
    ref = tracker.anchored(raw)
    torch.testing.assert_close(ref.root_pos[0, :2], sim.root_pos[0, :2], atol=1e-5, rtol=0)
    # the heading is not synchronised (DeepMimic's sync_char_root_rot false): the reference
    # keeps the clip's, so a character that turned is 0.4 rad off it
    torch.testing.assert_close(R.heading(ref.root_quat[0]), R.heading(raw.root_quat[0]))
    torch.testing.assert_close(R.heading(sim.root_quat[0]) - R.heading(ref.root_quat[0]),
                               torch.tensor(0.4))
    # only a ground shift: root-relative key bodies are the clip's
    torch.testing.assert_close(ref.key_pos[0] - ref.root_pos[0],
                               raw.key_pos[0] - raw.root_pos[0], atol=1e-5, rtol=0)
    torch.testing.assert_close(ref.root_pos[1:], raw.root_pos[1:])  # others keep identity
    assert len(tracker.reanchor(sim, raw, clips, times)) == 0  # once per cycle
    state = tracker.state_dict()
    other = ReferenceTracker(library, 3, torch.device("cpu"))
    other.load_state_dict(state)
    torch.testing.assert_close(other.anchored(raw).root_pos, ref.root_pos)


def test_reanchoring_keeps_a_drifting_character_near_its_reference(library):
    """A character that follows the clip but drifts on the ground (2 cm back and 1 cm aside
    per cycle, as a lagging policy would): without re-anchoring its distance to the reference
    grows every cycle; with it, the distance stays below one cycle's drift (2.2 cm)."""
    dur = float(library.durations[0])
    times = np.arange(0.0, 8 * dur, 1 / 30)
    clips = np.zeros(1, dtype=np.int64)
    tracker = ReferenceTracker(library, 1, torch.device("cpu"))
    tracker.reset(np.arange(1), clips, times[:1])
    gaps, fixed_gaps = [], []
    for t in times:
        raw, bodies = _raw(library, np.array([t]))
        k = torch.tensor([t / dur], dtype=torch.float32)
        sim = shifted(raw, torch.cat([-0.02 * k, 0.01 * k])[None])
        ref = tracker.anchored(raw)
        gaps.append(float((sim.root_pos - ref.root_pos)[0, :2].norm()))
        fixed_gaps.append(float((sim.root_pos - raw.root_pos)[0, :2].norm()))
        tracker.reanchor(sim, raw, clips, np.array([t]))
    assert fixed_gaps[-1] > 0.17
    assert max(gaps) < 0.023


def test_observation_holds_phase_and_reference_frames(library):
    env = _env(library, 4, start_at_zero=True)
    assert frame_dim() == 3 + 6 + 28 + 3 * 4
    obs = env.reset()
    state = env.sim_state()
    assert torch.equal(obs[:, :81], F.amp_features(state))
    torch.testing.assert_close(obs[:, 81:83], torch.tensor([[0.0, 1.0]] * 4))  # phase 0
    raw, _ = _raw(library, np.full(4, env.dt))
    torch.testing.assert_close(obs[:, 83:83 + 49], relative_frame(state, raw))
    same = relative_frame(state, state)  # the character seen from itself: no offset
    torch.testing.assert_close(same[:, :3], torch.zeros(4, 3))
    torch.testing.assert_close(same[:, 9:37], state.joint_pos)
    torch.testing.assert_close(same[:, 37:], F.amp_features(state)[:, -12:])  # key bodies
    env2 = _env(library, 4, track_frames=1)
    assert env2.num_obs == 81 + 2 + 49


def test_far_from_the_reference_terminates(library):
    env = _env(library, 2, start_at_zero=True)
    env.reset()
    s = env.backend.state()
    qpos, qvel = s.qpos.copy(), s.qvel.copy()
    qpos[1, 0] += 1.5  # world 1 displaced 1.5 m along x: its hands and feet are > 1 m off
    env.backend.set_state(np.arange(2), qpos, qvel)
    _, _, term, _, info = env.step(torch.zeros(2, 28))
    assert term.tolist() == [False, True]
    env = _env(library, 2, start_at_zero=True, track_termination_m=0.0)
    env.reset()
    env.backend.set_state(np.arange(2), qpos, qvel)
    _, _, term, _, _ = env.step(torch.zeros(2, 28))
    assert term.tolist() == [False, False]


def test_observation_after_a_cycle_boundary_uses_the_new_anchor(library):
    # no termination of any kind: the (falling) character reaches the next cycle
    env = _env(library, 1, start_at_zero=True, early_termination=False,
               termination_height=-1.0, track_termination_m=0.0)
    env.reset()
    steps = int(np.ceil(library.durations[0] / env.dt))  # into the second cycle
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(torch.zeros(1, 28))
        assert not (term.any() or trunc.any())
    assert env.tracking.tracker.cycle[0] == 1 and float(env.tracking.tracker.shift.abs().sum()) > 0
    raw, bodies = _raw(library, env.reference_time() + env.dt)
    ref = env.tracking.tracker.anchored(raw)
    torch.testing.assert_close(obs[:, 83:83 + 49], relative_frame(env.sim_state(), ref))


def test_a_reset_world_starts_its_centre_of_mass_velocity_on_the_reference(library):
    """After a reference-state reset the previous centres are the character's and the
    reference's (equal there); one step on, the character still moves with the reference:
    both centre-of-mass velocities are near the clip's walking speed (within 0.5 m/s
    under zero actions)."""
    env = _env(library, 4)
    env.reset()
    tracker = env.tracking.tracker
    torch.testing.assert_close(tracker.prev_com, tracker.prev_ref_com, atol=1e-4, rtol=0)
    raw_com = env.tracking.tracker.prev_ref_com.clone()
    env.step(torch.zeros(4, 28))
    ref_vel = (env.tracking.tracker.prev_ref_com - raw_com) / env.dt
    sim_vel = (env.tracking.tracker.prev_com - raw_com) / env.dt
    assert float(ref_vel[:, :2].norm(dim=-1).min()) > 0.5  # the walk moves on
    assert float((sim_vel - ref_vel).norm(dim=-1).max()) < 0.5
