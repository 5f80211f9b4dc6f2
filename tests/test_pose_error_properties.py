"""The calibration of `reference_match` on real clips (issue 29). Each bound is a number that
e5b0c69's endpoint-pinned, native-rate DTW missed (values in the issue's closing note)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motionprior.characters.humanoid28 import HINGES
from motionprior.motion.io import load_motion
from motionprior.motion.motion import Motion, interpolate, resample
from motionprior.motion.pose_error import (
    local,
    pose_error,
    prepare_reference,
    reference_error,
)
from motionprior.sim.kinematics import pose_bodies, with_kinematics

RATE = 30.0  # the policy's rate: rollouts are 30 Hz


@pytest.fixture(scope="module")
def walk():
    return with_kinematics(load_motion("walk"))


def _played(motion, t0: float, seconds: float = 10.0, speed: float = 1.0) -> np.ndarray:
    """Body positions of the clip played from `t0` at `speed`, sampled at RATE."""
    return pose_bodies(interpolate(motion, t0 + speed * np.arange(int(seconds * RATE)) / RATE))


def _ref(motion, loop: bool | None = None):
    return prepare_reference(motion.body_pos, motion.fps,
                             motion.loop if loop is None else loop, RATE, motion.name)


@pytest.mark.parametrize("loop", [True, False], ids=["looping", "one-cycle-copy"])
def test_clip_against_itself_at_twelve_phases(walk, loop: bool) -> None:
    ref = _ref(walk, loop)
    assert ref.periodic  # the copy closes within LOOP_CLOSURE_M: tiled like the loop
    errors = [reference_error(_played(walk, k / 12 * walk.duration), ref) for k in range(12)]
    assert max(errors) <= 0.003  # issue bound 0.006; e5b0c69: up to 0.061 for the copy


def test_yawed_copy_scores_as_the_unyawed_in_the_heading_frame(walk) -> None:
    bodies = _played(walk, 0.4)
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    yawed = bodies @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + np.array([3.0, -2.0, 0])
    ref = _ref(walk)
    assert reference_error(yawed, ref) == pytest.approx(reference_error(bodies, ref), abs=1e-9)
    assert reference_error(yawed, ref, heading=False) > 0.05  # world axes score the turn


def test_reference_at_30_60_120_hz_scores_the_same(walk) -> None:
    bodies = _played(walk, 0.25)
    scores = []
    for fps in (walk.fps, 2 * walk.fps, 4 * walk.fps):
        ref = with_kinematics(resample(walk, fps))  # non-looping, closing: tiled
        scores.append(reference_error(bodies, _ref(ref)))
    assert max(scores) - min(scores) <= 0.001  # e5b0c69: 0.177 / 0.206 / 0.207 m


@pytest.mark.parametrize("speed", [0.8, 1.2])
def test_cadence_change_of_20_percent(walk, speed: float) -> None:
    assert reference_error(_played(walk, 0.1, speed=speed), _ref(walk)) <= 0.006


def test_arms_raised_45_degrees_cost_what_time_aligned_eq10_says(walk) -> None:
    raised = walk.joint_pos.copy()
    for name in ("right_shoulder_x", "left_shoulder_x"):
        i = [h.name for h in HINGES].index(name)
        raised[:, i] += np.radians(45) * (1 if name.startswith("left") else -1)
    other = with_kinematics(walk.with_frames(joint_pos=raised))
    times = 0.3 + np.arange(300) / RATE
    bodies = pose_bodies(interpolate(other, times))
    aligned = pose_error(local(bodies), local(pose_bodies(interpolate(walk, times))))
    matched = reference_error(bodies, _ref(walk))
    assert aligned > 0.03
    assert matched == pytest.approx(aligned, rel=0.2)


def test_a_frozen_character_does_not_match_a_walk(walk) -> None:
    frozen = np.repeat(_played(walk, 0.3, seconds=1 / RATE), 300, axis=0)
    assert reference_error(frozen, _ref(walk)) > 0.04


def test_a_clip_cut_mid_cycle_is_matched_by_segments(walk) -> None:
    # 1.5 cycles, not closing: each half-length segment finds its stretch at any phase
    s = interpolate(walk, np.arange(int(1.5 * walk.duration * walk.fps) + 1) / walk.fps)
    half = with_kinematics(Motion(name="walk-1.5", source="test", fps=walk.fps, loop=False,
                                  root_pos=s["root_pos"], root_quat=s["root_quat"],
                                  joint_pos=s["joint_pos"]))
    ref = _ref(half)
    assert not ref.periodic and ref.closure_m > 0.1
    errors = [reference_error(_played(walk, k / 6 * walk.duration), ref) for k in range(6)]
    assert max(errors) <= 0.006


def test_deepmimic_walk_against_protomotions_walk(walk, shared_data: Path) -> None:
    pm = with_kinematics(load_motion(shared_data / "protomotions" / "amp_humanoid_walk.npy"))
    ref = _ref(pm)
    assert ref.periodic and ref.closure_m < 0.015
    errors = [reference_error(_played(walk, k / 4 * walk.duration, 20.0), ref)
              for k in range(4)]
    # the two walks' best-phase distance is ~0.018 m; e5b0c69 scored playback at 0.043 m
    assert 0.015 <= np.mean(errors) <= 0.021
