"""Clip health report and the opt-in fixes."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from motionprior.characters import humanoid28 as H
from motionprior.motion import health
from motionprior.motion.io import load_motion
from motionprior.motion.motion import Motion
from motionprior.sim.kinematics import motion_qpos, with_kinematics


@pytest.fixture(scope="module")
def walk() -> Motion:
    return with_kinematics(load_motion("walk"))


def _frames(m: Motion, idx: np.ndarray, **changes) -> Motion:
    """Frames idx of m as a new clip, with FK recomputed."""
    return with_kinematics(m.with_frames(root_pos=m.root_pos[idx], root_quat=m.root_quat[idx],
                                         joint_pos=m.joint_pos[idx], **changes))


def test_clean_clip_reports_nothing_to_fix(walk: Motion) -> None:
    r = health.inspect(walk)
    assert r["duplicates"] == {"count": 0, "unique_poses": 39, "every_pose_twice": False,
                               "effective_fps": None}
    assert r["joint_limits"] == {} and r["angle_wraps"] == {}
    assert abs(r["ground"]["min_m"]) < 0.01  # the DeepMimic walk stands on the floor
    assert r["loop"]["loops"] and "best_start_frame" not in r["loop"]


def test_every_pose_twice_is_found_and_dedup_undoes_it(walk: Motion) -> None:
    doubled = _frames(walk, np.repeat(np.arange(39), 2), fps=walk.fps * 2, loop=False)
    r = health.inspect(doubled)["duplicates"]
    assert r == {"count": 39, "unique_poses": 39, "every_pose_twice": True,
                 "effective_fps": round(walk.fps, 4)}
    assert "every pose stored twice: 39 poses" in health.findings(health.inspect(doubled))[0]
    fixed = health.dedup(doubled)
    np.testing.assert_array_equal(fixed.joint_pos, walk.joint_pos)
    np.testing.assert_array_equal(fixed.body_pos, walk.body_pos)  # FK stays consistent
    # kept frames 0, 2, ..., 76: 38 intervals over 76 / (2 fps) s, i.e. the original fps
    assert fixed.fps == pytest.approx(walk.fps, rel=1e-12)
    assert fixed.fixes == ("dedup",) and doubled.fixes == ()


def test_single_duplicate_is_counted_not_every_pose(walk: Motion) -> None:
    idx = np.insert(np.arange(39), 10, 9)
    r = health.inspect(_frames(walk, idx))["duplicates"]
    assert r["count"] == 1 and not r["every_pose_twice"]


def test_dedup_of_a_single_pose_refuses(walk: Motion) -> None:
    with pytest.raises(ValueError, match="same pose"):
        health.dedup(_frames(walk, np.zeros(5, dtype=int)))


def test_lowest_foot_point_matches_mujoco_boxes(walk: Motion) -> None:
    model = H.build_model()
    data = mujoco.MjData(model)
    ours = health.lowest_foot_point(walk)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    for i in (0, 17, 38):
        data.qpos[:] = motion_qpos(walk.root_pos[i], walk.root_quat[i], walk.joint_pos[i])
        mujoco.mj_kinematics(model, data)
        low = np.inf
        for name in H.FOOT_BODIES:
            g = model.geom(f"{name}_geom").id
            corners = data.geom_xpos[g] + (signs * model.geom_size[g]) @ \
                data.geom_xmat[g].reshape(3, 3).T
            low = min(low, corners[:, 2].min())
        assert ours[i] == pytest.approx(low, abs=1e-9)


def test_ground_clip_and_frame(walk: Motion) -> None:
    sunk = _frames(walk, np.arange(39))
    sunk = with_kinematics(sunk.with_frames(root_pos=sunk.root_pos - [0, 0, 0.08]))
    g = health.inspect(sunk)["ground"]
    assert g["min_m"] < -0.08 and g["frames_below_1cm"] == 39
    clip = health.ground(sunk, "clip")
    low = health.lowest_foot_point(clip)
    assert low.min() == pytest.approx(0.0, abs=1e-12)
    # one shift for the clip keeps the per-frame pattern
    np.testing.assert_allclose(np.diff(low), np.diff(health.lowest_foot_point(sunk)))
    # the shifted FK equals fresh FK of the shifted frames
    np.testing.assert_allclose(clip.body_pos, with_kinematics(clip).body_pos, atol=1e-12)
    frame = health.ground(sunk, "frame")
    np.testing.assert_allclose(health.lowest_foot_point(frame), 0.0, atol=1e-12)
    assert clip.fixes == ("ground-clip",) and frame.fixes == ("ground-frame",)
    with pytest.raises(ValueError, match="mode"):
        health.ground(sunk, "median")


def test_fixes_that_need_fk_say_so() -> None:
    bare = load_motion("walk")
    for fix in (health.ground, health.trim_loop, health.lowest_foot_point):
        with pytest.raises(ValueError, match="with_kinematics"):
            fix(bare)
    assert health.inspect(bare)["ground"] is None


def test_best_loop_and_trim_loop(walk: Motion) -> None:
    # one walk cycle, then frames 0..10 again: the last frame is frame 10's pose
    idx = np.concatenate([np.arange(39), np.arange(11)])
    clip = _frames(walk, idx, loop=False)
    r = health.inspect(clip)["loop"]
    assert r["best_start_frame"] == 10 and r["best_start_m"] == pytest.approx(0.0, abs=1e-12)
    assert r["last_to_first_m"] > 0.05
    assert any("does not loop" in f for f in health.findings(health.inspect(clip)))
    trimmed = health.trim_loop(clip)
    assert trimmed.loop and trimmed.num_frames == 40 and trimmed.fixes == ("trim-loop",)
    np.testing.assert_array_equal(trimmed.joint_pos[0], trimmed.joint_pos[-1])
    assert health.inspect(trimmed)["loop"]["last_to_first_m"] == pytest.approx(0, abs=1e-12)


def test_joint_limits_and_clamp(walk: Motion) -> None:
    i = next(k for k, h in enumerate(H.HINGES) if h.name == "right_knee")
    joint_pos = walk.joint_pos.copy()
    joint_pos[5:8, i] = H.joint_ranges()[i, 1] + 0.5  # knee bent the wrong way
    bad = walk.with_frames(joint_pos=joint_pos)
    lim = health.inspect(bad)["joint_limits"]
    assert lim["right_knee"] == {"max_excess_rad": 0.5, "frames": 3}
    fixed = health.clamp_limits(bad)
    assert health.inspect(fixed)["joint_limits"] == {}
    assert fixed.body_pos is None and fixed.fixes == ("clamp-limits",)
    assert np.all(fixed.joint_pos[5:8, i] == H.joint_ranges()[i, 1])


def test_angle_wraps(walk: Motion) -> None:
    joint_pos = walk.joint_pos.copy()
    joint_pos[20:, 0] += 2 * np.pi  # chest_x wraps once, as a naive Euler conversion would
    r = health.inspect(walk.with_frames(joint_pos=joint_pos))
    assert r["angle_wraps"] == {"chest_x": 1}


def test_fixes_chain_in_order(walk: Motion) -> None:
    doubled = _frames(walk, np.repeat(np.arange(39), 2), loop=False)
    m = health.ground(health.dedup(doubled), "clip")
    assert m.fixes == ("dedup", "ground-clip")


def test_isaacgymenvs_walk_findings(shared_data: Path) -> None:
    m = with_kinematics(load_motion(shared_data / "isaacgymenvs" / "amp_humanoid_walk.npy"))
    r = health.inspect(m)
    assert r["duplicates"]["every_pose_twice"] and r["duplicates"]["unique_poses"] == 77
    assert r["duplicates"]["effective_fps"] == 30.0
    assert r["ground"]["first_m"] == pytest.approx(-0.08, abs=0.005)
    assert r["ground"]["last_m"] == pytest.approx(0.002, abs=0.002)
    assert r["loop"]["last_to_first_m"] > 0.2
    d = health.dedup(m)
    assert d.num_frames == 77 and d.fps == pytest.approx(30.0)
    lp = health.inspect(d)["loop"]
    assert lp["best_start_frame"] == 45 and lp["best_start_m"] < 0.011
