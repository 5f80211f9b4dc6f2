"""poselib AMP-humanoid clips onto humanoid28, and the conversion floor."""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

import numpy as np
import pytest

from motionprior.characters import humanoid28 as H
from motionprior.eval.floor import conversion_floor
from motionprior.motion import quat as Q
from motionprior.motion.amp_humanoid import poselib_to_motion
from motionprior.motion.errors import MotionFileError
from motionprior.motion.io import load_motion
from motionprior.motion.poselib import load_poselib


def _wrap(a: np.ndarray) -> dict:
    return {"arr": a, "context": {"dtype": str(a.dtype)}}


def amp_poselib_dict(joint_pos: np.ndarray, root_pos: np.ndarray, root_quat: np.ndarray,
                     knee_swing: float = 0.0) -> OrderedDict:
    """poselib to_dict() of the AMP humanoid posed by humanoid28 hinge angles (T, 28)."""
    t = joint_pos.shape[0]
    slices = H.dof_slices()
    local = np.tile([1.0, 0, 0, 0], (t, len(H.BODIES), 1))
    local[:, 0] = root_quat
    for j, b in enumerate(H.BODIES):
        if b.joint_type == "ball":
            local[:, j] = Q.quat_from_euler_xyz(joint_pos[:, slices[b.joint]])
        elif b.joint_type == "hinge":
            local[:, j] = Q.quat_from_axis_angle(np.array(H.REVOLUTE_AXIS),
                                                 joint_pos[:, slices[b.joint]][:, 0])
            if knee_swing:  # a rotation no hinge can express
                local[:, j] = Q.quat_mul(local[:, j],
                                         Q.quat_from_axis_angle(np.array([1.0, 0, 0]),
                                                                np.full(t, knee_swing)))
    offsets = np.array([b.pos for b in H.BODIES], dtype=np.float64)
    offsets[0] = (0, 0, 1.0)  # poselib stores a root offset it then ignores
    parents = [-1] + [H.BODY_NAMES.index(b.parent) for b in H.BODIES[1:]]
    return OrderedDict(
        rotation=_wrap(local[..., [1, 2, 3, 0]].astype(np.float32)),
        root_translation=_wrap(root_pos.astype(np.float32)),
        global_velocity=_wrap(np.zeros((t, len(H.BODIES), 3), np.float32)),
        global_angular_velocity=_wrap(np.zeros((t, len(H.BODIES), 3), np.float32)),
        skeleton_tree=OrderedDict(
            node_names=list(H.BODY_NAMES),
            parent_indices=_wrap(np.array(parents, dtype=np.int64)),
            local_translation=_wrap(offsets.astype(np.float32)),
        ),
        is_local=True, fps=np.array(30), __name__="SkeletonMotion",
    )


def _save(path: Path, d: OrderedDict) -> Path:
    np.save(path, np.array(d, dtype=object), allow_pickle=True)
    return path


def _random_pose(t: int = 20, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    # Smooth in time, inside the Euler chart (|y| < pi/2) so the decomposition is unique.
    base = rng.uniform(-0.8, 0.8, size=(1, H.NUM_DOF))
    joint_pos = base + 0.3 * np.sin(np.linspace(0, 3, t))[:, None] * rng.normal(size=H.NUM_DOF)
    for name in ("right_knee", "left_knee"):
        joint_pos[:, H.dof_slices()[name]] = -np.abs(joint_pos[:, H.dof_slices()[name]])
    root_pos = np.stack([np.linspace(0, 1, t), np.zeros(t), np.full(t, 0.9)], axis=1)
    root_quat = Q.quat_normalize(rng.normal(size=(t, 4)) * 0.1 + [1, 0, 0, 0])
    return joint_pos, root_pos, root_quat


def test_round_trip_recovers_hinge_angles(tmp_path: Path) -> None:
    joint_pos, root_pos, root_quat = _random_pose()
    path = _save(tmp_path / "amp.npy", amp_poselib_dict(joint_pos, root_pos, root_quat))
    m = poselib_to_motion(load_poselib(path), path)
    assert m.num_frames == 20 and m.fps == 30.0 and not m.loop
    assert m.source == str(path) and m.name == "amp"
    np.testing.assert_allclose(m.joint_pos, joint_pos, atol=1e-5)  # float32 storage
    np.testing.assert_allclose(m.root_pos, root_pos, atol=1e-6)
    np.testing.assert_allclose(np.abs(np.sum(m.root_quat * root_quat, axis=1)), 1, atol=1e-6)
    # load_motion dispatches .npy files here
    np.testing.assert_array_equal(load_motion(path).joint_pos, m.joint_pos)


def test_conversion_floor_is_zero_for_exact_skeleton(tmp_path: Path) -> None:
    path = _save(tmp_path / "amp.npy", amp_poselib_dict(*_random_pose()))
    floor = conversion_floor(path)
    assert floor["frames"] == 20
    assert floor["mean_m"] < 1e-5 and floor["max_m"] < 1e-5 and floor["max_body_world_m"] < 1e-5


def test_conversion_floor_sees_swing_a_hinge_cannot_express(tmp_path: Path) -> None:
    path = _save(tmp_path / "amp.npy", amp_poselib_dict(*_random_pose(), knee_swing=0.3))
    floor = conversion_floor(path)
    # a 0.3 rad sideways knee moves the foot (shin 0.41 m) by ~0.12 m; averaged over bodies
    assert 0.005 < floor["mean_m"] < 0.05


def test_refuses_24_body_skeleton(tmp_path: Path) -> None:
    d = amp_poselib_dict(*_random_pose(t=3))
    t, j = 3, 24
    d["rotation"] = _wrap(np.tile(np.array([0, 0, 0, 1], np.float32), (t, j, 1)))
    d["skeleton_tree"]["node_names"] = [f"J{i}" for i in range(j)]
    d["skeleton_tree"]["parent_indices"] = _wrap(np.arange(-1, j - 1, dtype=np.int64))
    d["skeleton_tree"]["local_translation"] = _wrap(np.zeros((j, 3), np.float32))
    path = _save(tmp_path / "smpl.npy", d)
    with pytest.raises(MotionFileError, match="24 bodies") as err:
        poselib_to_motion(load_poselib(path), path)
    assert err.value.path == path


def test_refuses_renamed_body(tmp_path: Path) -> None:
    d = amp_poselib_dict(*_random_pose(t=3))
    d["skeleton_tree"]["node_names"][2] = "skull"
    path = _save(tmp_path / "renamed.npy", d)
    with pytest.raises(MotionFileError, match="skull"):
        poselib_to_motion(load_poselib(path), path)


def test_refuses_different_tree(tmp_path: Path) -> None:
    d = amp_poselib_dict(*_random_pose(t=3))
    parents = d["skeleton_tree"]["parent_indices"]["arr"].copy()
    parents[2] = 0  # head on the pelvis
    d["skeleton_tree"]["parent_indices"] = _wrap(parents)
    path = _save(tmp_path / "tree.npy", d)
    with pytest.raises(MotionFileError, match="parents"):
        poselib_to_motion(load_poselib(path), path)


def test_refuses_different_bone_lengths(tmp_path: Path) -> None:
    d = amp_poselib_dict(*_random_pose(t=3))
    d["skeleton_tree"]["local_translation"]["arr"][10] *= 1.1  # a longer shin
    path = _save(tmp_path / "long.npy", d)
    with pytest.raises(MotionFileError, match="right_shin offset"):
        poselib_to_motion(load_poselib(path), path)


@pytest.mark.parametrize("rel", ["isaacgymenvs/amp_humanoid_walk.npy",
                                 "protomotions/amp_humanoid_walk.npy",
                                 "isaacgymenvs/amp_humanoid_run.npy",
                                 "isaacgymenvs/amp_humanoid_dance.npy"])
def test_real_amp_files_convert_below_target(shared_data: Path, rel: str) -> None:
    floor = conversion_floor(shared_data / rel)
    assert floor["max_m"] <= 0.01  # the target
    assert floor["max_m"] < 1e-6  # what the exact decomposition reaches (float32 files)


def test_real_smpl_file_is_refused(shared_data: Path) -> None:
    path = shared_data / "protomotions" / "smpl_humanoid_walk.npy"
    with pytest.raises(MotionFileError, match="24 bodies"):
        load_motion(path)
