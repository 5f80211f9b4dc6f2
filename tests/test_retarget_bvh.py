"""BVH on humanoid28 (export, exact import) and retargeting of foreign skeletons by IK."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import bvh as bvh_pkg
import numpy as np
import pytest

from motionprior.characters import humanoid28 as H
from motionprior.cli.main import main
from motionprior.motion import bvh_humanoid28 as BH
from motionprior.motion.bvh import Bvh, BvhJoint, format_bvh, forward_kinematics, parse_bvh
from motionprior.motion.errors import MotionFileError
from motionprior.motion.io import load_motion
from motionprior.motion.motion import interpolate
from motionprior.retarget.bvh_import import retarget_bvh
from motionprior.retarget.load import load_clip
from motionprior.sim.kinematics import with_kinematics

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def walk():
    return with_kinematics(load_motion("walk"))


@pytest.mark.parametrize("unit", ["m", "cm"])
def test_export_is_humanoid28_in_y_up_and_imports_back_exactly(walk, unit, tmp_path):
    exported = BH.to_bvh(walk.root_pos, walk.root_quat, walk.joint_pos, walk.fps, unit)
    path = tmp_path / "walk.bvh"
    path.write_text(format_bvh(exported))
    # the file's own forward kinematics (BVH conventions) puts every body where MuJoCo does
    pos, _, _ = forward_kinematics(parse_bvh(path.read_text()))
    per_m = BH.UNIT_SCALE[unit]
    np.testing.assert_allclose(pos / per_m, walk.body_pos @ BH.M.T, atol=1e-5)
    back, report = load_clip(path)
    assert report is None  # humanoid28's own skeleton: converted, not retargeted
    np.testing.assert_allclose(with_kinematics(back).body_pos, walk.body_pos, atol=1e-5)
    other = bvh_pkg.Bvh(path.read_text())  # an independent reader
    assert other.get_joints_names() == list(H.BODY_NAMES)
    assert other.nframes == walk.num_frames
    root = np.array([other.frame_joint_channels(f, "pelvis", ["Xposition", "Yposition",
                                                              "Zposition"])
                     for f in range(other.nframes)])
    np.testing.assert_allclose(root / per_m, walk.root_pos @ BH.M.T, atol=1e-5)


def test_policy_rollout_exports_and_round_trips(tmp_path):
    from motionprior.viz.playback import PolicySource

    out = tmp_path / "rollout.bvh"
    assert main(["motion", "export", str(REPO / "checkpoints" / "walk"), "-o", str(out),
                 "--seconds", "10"]) == 0
    pb = PolicySource(REPO / "checkpoints" / "walk").playback(0, 30.0, 10.0)
    back, _ = load_clip(out)
    assert back.num_frames == pb.num_frames == 300
    ref = with_kinematics(replace(back, root_pos=pb.qpos[:, 0, :3], root_quat=pb.qpos[:, 0, 3:7],
                                  joint_pos=pb.qpos[:, 0, 7:]))
    np.testing.assert_allclose(with_kinematics(back).body_pos, ref.body_pos, atol=1e-5)
    other = bvh_pkg.Bvh(out.read_text())
    assert len(other.get_joints_names()) == 15 and other.nframes == 300


CMU_NAMES = {"pelvis": "Hips", "torso": "Spine", "head": "Neck1",
             "right_upper_arm": "RightArm", "right_lower_arm": "RightForeArm",
             "right_hand": "RightHand", "left_upper_arm": "LeftArm",
             "left_lower_arm": "LeftForeArm", "left_hand": "LeftHand",
             "right_thigh": "RightUpLeg", "right_shin": "RightLeg", "right_foot": "RightFoot",
             "left_thigh": "LeftUpLeg", "left_shin": "LeftLeg", "left_foot": "LeftFoot"}


def cmu_named(exported: Bvh) -> Bvh:
    """humanoid28's skeleton under CMU joint names, with the CMU joints it lacks added as
    channel-less children where the retarget's key points expect them (toes, head, Spine1)."""
    joints = [replace(j, name=CMU_NAMES[j.name], end_site=None) for j in exported.joints]
    idx = {j.name: i for i, j in enumerate(joints)}
    per_m = np.linalg.norm(joints[idx["RightLeg"]].offset) / 0.421546
    for name, parent, off in (("RightToeBase", "RightFoot", (0.11, 0, -0.025)),
                              ("LeftToeBase", "LeftFoot", (0.11, 0, -0.025)),
                              ("Head", "Neck1", (0, 0, 0.08)), ("Spine1", "Spine", (0, 0, 0))):
        joints.append(BvhJoint(name, idx[parent], BH.M @ np.array(off) * per_m, (), None))
    return Bvh(tuple(joints), exported.frame_time, exported.values)


@pytest.mark.parametrize("unit", ["m", "cm"])
def test_retarget_of_a_foreign_skeleton_with_our_proportions_recovers_the_motion(walk, unit):
    """A CMU-named skeleton with humanoid28's bones: unit, up axis and leg scale are detected,
    and IK recovers every body to within 2 mm."""
    src = cmu_named(BH.to_bvh(walk.root_pos, walk.root_quat, walk.joint_pos, walk.fps, unit))
    motion, report = retarget_bvh(src, "synthetic.bvh")
    assert report.source_skeleton == "cmu" and report.unit == unit and report.up_axis == "y"
    assert report.leg_scale == pytest.approx(1.0, abs=1e-6)
    assert report.residual_max_m < 2e-3 and report.proportion_max_m < 1e-6
    assert not report.dropped_first_frame
    err = np.linalg.norm(with_kinematics(motion).body_pos - walk.body_pos, axis=-1)
    assert err.max() < 2e-3


def test_retarget_scales_a_smaller_person_to_our_legs(walk):
    """The same motion on a skeleton 0.8x our size (every offset and the root path): targets
    scale back by 1.25, so the retarget is the same motion."""
    src = cmu_named(BH.to_bvh(walk.root_pos, walk.root_quat, walk.joint_pos, walk.fps))
    small = Bvh(tuple(replace(j, offset=0.8 * j.offset) for j in src.joints), src.frame_time,
                np.concatenate([0.8 * src.values[:, :3], src.values[:, 3:]], axis=1))
    motion, report = retarget_bvh(small, "small.bvh", scale=1.0)
    assert report.leg_scale == pytest.approx(1.25) and report.unit == "given"
    err = np.linalg.norm(with_kinematics(motion).body_pos - walk.body_pos, axis=-1)
    assert err.max() < 2e-3


def test_a_calibration_first_frame_is_dropped(walk):
    """The walk captured at 120 fps, as CMU is, with a rest pose before its first frame."""
    s = interpolate(walk, np.arange(0.0, walk.duration, 1 / 120))
    src = cmu_named(BH.to_bvh(s["root_pos"], s["root_quat"], s["joint_pos"], 120.0))
    rest = np.concatenate([src.values[:1, :6], np.zeros((1, src.values.shape[1] - 6))], 1)
    motion, report = retarget_bvh(replace(src, values=np.concatenate([rest, src.values])),
                                  "calib.bvh")
    assert report.dropped_first_frame and motion.num_frames == len(src.values)
    assert report.max_joint_step_rad < 0.2
    _, kept = retarget_bvh(src, "capture.bvh")
    assert not kept.dropped_first_frame


def test_unknown_skeleton_and_unit_are_one_line_errors(walk):
    src = cmu_named(BH.to_bvh(walk.root_pos, walk.root_quat, walk.joint_pos, walk.fps))
    renamed = replace(src, joints=tuple(replace(j, name=j.name + "_x") for j in src.joints))
    with pytest.raises(MotionFileError, match="unknown skeleton .19 joints: Hips_x"):
        retarget_bvh(renamed, "odd.bvh")
    tiny = Bvh(tuple(replace(j, offset=1e-4 * j.offset) for j in src.joints), src.frame_time,
               src.values)
    with pytest.raises(MotionFileError, match="cannot tell the length unit.*--scale"):
        retarget_bvh(tiny, "tiny.bvh")


def test_cli_info_on_a_malformed_bvh_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 x\n")
    p = subprocess.run([sys.executable, "-m", "motionprior.cli.main", "motion", "info",
                        str(bad)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.splitlines() == [f"error: {bad}: line 4: an OFFSET value is not a "
                                     "number: 'x'"]


def test_cli_export_refuses_a_bad_output_and_writes_nothing(tmp_path, capsys):
    assert main(["motion", "export", "walk", "-o", str(tmp_path / "walk.txt")]) == 2
    assert "output must be a .bvh file" in capsys.readouterr().err
    assert main(["motion", "export", "walk", "-o", str(tmp_path / "no" / "w.bvh")]) == 2
    assert list(tmp_path.iterdir()) == []


def test_cmu_captures_retarget_smoothly(shared_data: Path):
    """The shared CMU captures: detected as CMU units, y up; the calibration first frame of
    the cmu-mocap conversions dropped; no hinge jumps between frames beyond 0.65 rad (the
    largest, 35_01's ankle, follows a one-frame foot flick in the capture)."""
    for name in ("07_01", "09_01", "35_01", "131_01"):
        motion, report = load_clip(shared_data / "cmu" / f"{name}.bvh")
        assert report.unit == "cmu" and report.up_axis == "y", name
        assert report.dropped_first_frame == (name != "131_01"), name
        assert report.max_joint_step_rad < 0.65, name
        assert report.residual_mean_m < 1e-3, name


def test_render_and_serve_load_bvh_captures(walk, tmp_path):
    """The viewers' clip loader (render, serve) takes BVH: a foreign skeleton is retargeted."""
    from motionprior.viz.playback import load_clips

    path = tmp_path / "cap.bvh"
    path.write_text(format_bvh(cmu_named(BH.to_bvh(walk.root_pos, walk.root_quat,
                                                    walk.joint_pos, walk.fps))))
    clips = load_clips(path)
    assert list(clips) == ["cap"]
    err = np.linalg.norm(with_kinematics(clips["cap"]).body_pos - walk.body_pos, axis=-1)
    assert err.max() < 2e-3


@pytest.mark.parametrize("text, words", [
    ("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 2 Xposition\n}\nMOTION\nFrames: 1\n"
     "Frame Time: 0.1\n0 0\n", "joint 'Hips': unknown channel '}' (CHANNELS says 2)"),
    ("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 1 Xposition\n}\nMOTION\nFrames: 3\n"
     "Frame Time: 0.1\n0\n0\n", "MOTION has 2 values on 2 lines; 3 frames x 1 channels need 3"),
    ("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 1 Xposition\n}\nMOTION\nFrames: 2\n"
     "Frame Time: 0.1\n0\n0\n", "unknown skeleton (1 joints: Hips, ...)"),
])
def test_cli_convert_of_a_bad_bvh_writes_nothing(tmp_path, capsys, text, words):
    bad = tmp_path / "bad.bvh"
    bad.write_text(text)
    assert main(["motion", "convert", str(bad), str(tmp_path / "out.npz")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {bad}: ") and words in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.bvh"]


def test_motion_list_shows_captures_from_their_headers(walk, tmp_path, capsys):
    src = BH.to_bvh(walk.root_pos, walk.root_quat, walk.joint_pos, 30.0)
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "cap.bvh").write_text(format_bvh(cmu_named(src)))
    (tmp_path / "bad.bvh").write_text("HIERARCHY\n")
    assert main(["motion", "list", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "sub/cap" in out and f"{walk.num_frames}" in out and "30.00" in out
    assert "bad: line 1: file ends where 'ROOT' was expected" in out
