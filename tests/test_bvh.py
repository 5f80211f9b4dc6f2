"""BVH reader, forward kinematics and writer: hand-computed FK, an independent parser,
round trips, and malformed files."""

from __future__ import annotations

from pathlib import Path

import bvh as bvh_pkg  # an independent reader from the registry (dev dependency)
import numpy as np
import pytest

from motionprior.motion.bvh import format_bvh, forward_kinematics, load_bvh, parse_bvh
from motionprior.motion.errors import MotionFileError

SMALL = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 1 0
    CHANNELS 3 Xrotation Zrotation Yrotation
    End Site
    {
      OFFSET 0 1 0
    }
  }
  JOINT Leg
  {
    OFFSET 1 0 0
    CHANNELS 2 Zrotation Xrotation
    End Site
    {
      OFFSET 1 0 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.05
1 2 3 90 0 0   90 0 0   0 0
1 2 3 0 0 0    0 90 0   90 90
"""


def test_forward_kinematics_by_hand():
    b = parse_bvh(SMALL)
    assert b.names == ("Hips", "Chest", "Leg") and b.num_frames == 2 and b.frame_time == 0.05
    pos, rot, ends = forward_kinematics(b)
    # frame 0: root at (1, 2, 3) turned 90 deg about z; Chest 1 up in the root frame -> -x
    np.testing.assert_allclose(pos[0], [[1, 2, 3], [0, 2, 3], [1, 3, 3]], atol=1e-12)
    # Chest turned 90 deg about x: its End Site's (0, 1, 0) -> (0, 0, 1), unchanged by Rz
    np.testing.assert_allclose(ends[0, 0], [0, 2, 4], atol=1e-12)
    np.testing.assert_allclose(ends[0, 1], [1, 4, 3], atol=1e-12)  # Leg: (1,0,0) -> (0,1,0)
    # frame 1: the channel order is the composition order. Chest Zrotation 90 about the
    # moving axes after Xrotation 0 -> End Site at (-1, 0, 0) from the Chest; Leg "Zrotation
    # Xrotation" 90/90 is Rz Rx: (1, 0, 0) -> Rx -> (1, 0, 0) -> Rz -> (0, 1, 0)
    np.testing.assert_allclose(ends[1, 0], [0, 3, 3], atol=1e-12)
    np.testing.assert_allclose(ends[1, 1], [2, 3, 3], atol=1e-12)
    swapped = parse_bvh(SMALL.replace("CHANNELS 2 Zrotation Xrotation",
                                      "CHANNELS 2 Xrotation Zrotation"))
    # Rx Rz: (1, 0, 0) -> Rz -> (0, 1, 0) -> Rx -> (0, 0, 1)
    np.testing.assert_allclose(forward_kinematics(swapped)[2][1, 1], [2, 2, 4], atol=1e-12)
    np.testing.assert_allclose(rot[:, 0] @ rot[:, 0].transpose(0, 2, 1), np.eye(3)[None]
                               .repeat(2, 0), atol=1e-12)


def test_position_channels_on_a_child_add_to_its_offset():
    text = SMALL.replace("CHANNELS 3 Xrotation Zrotation Yrotation",
                         "CHANNELS 4 Yposition Xrotation Zrotation Yrotation")
    text = text.replace("90 0 0   0 0\n", "0.5 90 0 0   0 0\n").replace(
        "0 90 0   90 90\n", "0 0 90 0   90 90\n")
    pos, _, _ = forward_kinematics(parse_bvh(text))
    np.testing.assert_allclose(pos[0, 1], [-0.5, 2, 3], atol=1e-12)  # 1.5 up, turned to -x


def test_writer_round_trips_and_an_independent_reader_agrees(tmp_path: Path):
    b = parse_bvh(SMALL)
    path = tmp_path / "small.bvh"
    path.write_text(format_bvh(b))
    again = load_bvh(path)
    assert again.names == b.names and again.frame_time == b.frame_time
    for name in ("pos", "ends"):
        i = {"pos": 0, "ends": 2}[name]
        np.testing.assert_allclose(forward_kinematics(again)[i], forward_kinematics(b)[i],
                                   atol=1e-9)
    other = bvh_pkg.Bvh(path.read_text())
    assert other.get_joints_names() == list(b.names)
    assert other.nframes == 2 and other.frame_time == pytest.approx(0.05)
    assert other.frame_joint_channels(1, "Leg", ["Zrotation", "Xrotation"]) == [90, 90]


def test_cmu_capture_matches_an_independent_reader(shared_data: Path):
    path = shared_data / "cmu" / "07_01.bvh"
    b = load_bvh(path)
    other = bvh_pkg.Bvh(path.read_text())
    assert list(b.names) == other.get_joints_names()
    assert b.num_frames == other.nframes == 317
    for joint, sl in zip(b.joints, b.channel_slices(), strict=True):
        assert list(joint.channels) == other.joint_channels(joint.name)
        np.testing.assert_allclose(
            b.values[::50, sl], [other.frame_joint_channels(f, joint.name, list(joint.channels))
                                 for f in range(0, 317, 50)])
    pos, _, ends = forward_kinematics(b)
    assert pos.shape == (317, 31, 3) and ends.shape == (317, 7, 3)  # feet, hands, thumbs, head
    # a person in CMU units (about 0.056 m): the head end stands 27-32 units above the toes
    height = ends[0, :, 1].max() - ends[0, :, 1].min()
    assert 25 < height < 35


@pytest.mark.parametrize("edit, problem", [
    (lambda t: t.split("MOTION")[0], "file ends where MOTION was expected"),
    (lambda t: t.replace("CHANNELS 2 Zrotation Xrotation", "CHANNELS 3 Zrotation Xrotation"),
     "joint 'Leg': unknown channel 'End' (CHANNELS says 3)"),
    (lambda t: t.replace("Frames: 2", "Frames: 3"), "MOTION has 22 values on 2 lines; 3 "
                                                    "frames x 11 channels need 33"),
    (lambda t: t.replace("90 90\n", "90 abc\n"), "line 29: motion value is not a number: 'abc'"),
    (lambda t: t.replace("OFFSET 1 0 0", "OFFSET 1e9 0 0", 1), "absurd OFFSET"),
    (lambda t: t.replace("JOINT Leg", "JOINT Chest"), "joint 'Chest' appears twice"),
    (lambda t: t.replace("Xposition", "Wposition"), "unknown channel 'Wposition'"),
    (lambda t: t.replace("90 90\n", "90 nan\n"), "non-finite"),
    (lambda t: t.replace("Frame Time: 0.05", "Frame Time: 0"), "frame time must be positive"),
    (lambda t: t.replace("HIERARCHY", "HIERARCHIE"), "expected 'HIERARCHY'"),
    (lambda t: t.replace("MOTION", "ROOT Other { }\nMOTION"), "one ROOT per file"),
])
def test_malformed_files_are_one_line_errors_naming_the_file(tmp_path, edit, problem):
    path = tmp_path / "bad.bvh"
    path.write_text(edit(SMALL))
    with pytest.raises(MotionFileError) as err:
        load_bvh(path)
    assert str(err.value).startswith(f"{path}: ") and "\n" not in str(err.value)
    assert problem in str(err.value)
