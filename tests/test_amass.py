"""AMASS import: a tiny synthetic SMPL-family body model and AMASS-format files written by the
tests, the ProtoMotions SMPL walk as an FK round trip, and malformed inputs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motionprior.cli.main import main
from motionprior.motion import quat as Q
from motionprior.motion.errors import MotionFileError
from motionprior.retarget.amass import (
    SMPL_BODY,
    SMPL_PARENTS,
    amass_source,
    load_body_model,
    rotvec_to_matrix,
)
from motionprior.retarget.load import load_clip
from motionprior.sim.kinematics import with_kinematics

# SMPL's rest skeleton, roughly (metres, z up, facing +x, left +y), for 22 body joints
REST = np.array([
    [0, 0, 0.95], [0, 0.09, 0.87], [0, -0.09, 0.87], [-0.01, 0, 1.05], [0.01, 0.1, 0.48],
    [0.01, -0.1, 0.48], [-0.01, 0, 1.18], [-0.03, 0.1, 0.08], [-0.03, -0.1, 0.08],
    [0, 0, 1.24], [0.1, 0.11, 0.02], [0.1, -0.11, 0.02], [0, 0, 1.45], [0, 0.08, 1.37],
    [0, -0.08, 1.37], [0.02, 0, 1.55], [0, 0.18, 1.4], [0, -0.18, 1.4], [0, 0.45, 1.4],
    [0, -0.45, 1.4], [0, 0.7, 1.4], [0, -0.7, 1.4]])


def write_model(path: Path, joints: int = 22, seed: int = 0) -> np.ndarray:
    """A body model whose J_regressor mixes vertices; returns shapedirs for the test."""
    g = np.random.default_rng(seed)
    vertices = joints + 8
    reg = np.zeros((joints, vertices))
    reg[np.arange(joints), np.arange(joints)] = 0.7
    reg[:, joints:] = 0.3 / (vertices - joints)
    # choose v_template so that J_regressor . v_template is REST (extra vertices at 0)
    vt = np.zeros((vertices, 3))
    vt[:joints] = np.pad(REST, ((0, joints - 22), (0, 0)))[:joints] / 0.7
    shapedirs = g.normal(0, 0.01, (vertices, 3, 10))
    parents = np.array(list(SMPL_PARENTS) + [20 + (j % 2) for j in range(joints - 22)])
    parents[0] = 4294967295  # as SMPL's files store the root's parent
    np.savez(path, J_regressor=reg, v_template=vt, shapedirs=shapedirs,
             kintree_table=np.stack([parents.astype(np.uint32), np.arange(joints)]))
    return shapedirs


def write_amass(path: Path, poses: np.ndarray, trans: np.ndarray, betas: np.ndarray,
                rate_key: str = "mocap_framerate") -> Path:
    np.savez(path, poses=poses, trans=trans, betas=betas, gender=np.array("neutral"),
             **{rate_key: np.array(120.0)})
    return path


def test_body_model_joints_and_forward_kinematics_by_hand(tmp_path: Path):
    shapedirs = write_model(tmp_path / "model.npz", joints=24)
    model = load_body_model(tmp_path / "model.npz")
    betas = np.linspace(-1, 1, 16)  # more betas than the model has: the first 10 count
    reg = np.load(tmp_path / "model.npz")["J_regressor"]
    vt = np.load(tmp_path / "model.npz")["v_template"]
    want = reg @ (vt + np.einsum("vdb,b->vd", shapedirs, betas[:10]))
    np.testing.assert_allclose(model.joints(betas), want, atol=1e-12)
    poses = np.zeros((2, 72))
    poses[1, 3:6] = [np.pi / 2, 0, 0]  # left hip 90 deg about x: the leg swings to +y... up
    trans = np.array([[0.0, 0, 0], [1.0, 2.0, 0.0]])
    src = amass_source(write_amass(tmp_path / "a.npz", poses, trans, np.zeros(16)), model)
    rest = model.joints(np.zeros(16))[:22]
    np.testing.assert_allclose(src.positions[0], rest, atol=1e-12)
    np.testing.assert_allclose(src.rest, rest, atol=1e-12)
    hip, knee = SMPL_BODY.index("L_Hip"), SMPL_BODY.index("L_Knee")
    shin = rest[knee] - rest[hip]  # (0.01, 0.01, -0.39): Rx(90) -> (0.01, 0.39, 0.01)
    np.testing.assert_allclose(src.positions[1, knee],
                               rest[hip] + [1, 2, 0] + [shin[0], -shin[2], shin[1]], atol=1e-12)
    np.testing.assert_allclose(src.rotations[1, knee], rotvec_to_matrix(poses[1, 3:6]),
                               atol=1e-12)


def test_an_amass_walk_retargets(tmp_path: Path):
    """A synthetic gait (hips and knees swinging) on the 52-joint SMPL-H layout, read with
    either frame-rate key: unit m and z up detected, smooth, close to its own proportions."""
    write_model(tmp_path / "smplh.npz", joints=52)
    t = np.arange(240) / 120.0
    poses = np.zeros((240, 156))
    swing = 0.4 * np.sin(2 * np.pi * t)
    poses[:, 3 * SMPL_BODY.index("L_Hip") + 1] = swing  # about y: forward and back
    poses[:, 3 * SMPL_BODY.index("R_Hip") + 1] = -swing
    poses[:, 3 * SMPL_BODY.index("L_Knee") + 1] = 0.3 * (1 + np.sin(2 * np.pi * t))
    trans = np.stack([1.2 * t, 0 * t, 0 * t], -1)
    for key in ("mocap_framerate", "mocap_frame_rate"):
        path = write_amass(tmp_path / f"walk_{key}.npz", poses, trans, np.zeros(16), key)
        motion, report = load_clip(path, body_model=tmp_path / "smplh.npz")
        assert report.source_skeleton == "smpl" and report.unit == "m"
        assert report.up_axis == "z" and motion.fps == 120.0 and motion.num_frames == 240
        assert report.residual_mean_m < 1e-3 and report.max_joint_step_rad < 0.1
    fk = with_kinematics(motion)
    speed = np.linalg.norm(np.diff(fk.root_pos[:, :2], axis=0), axis=1).mean() * 120
    assert speed == pytest.approx(1.2 * report.leg_scale, rel=1e-3)


def test_protomotions_smpl_walk_round_trips_through_our_fk(shared_data: Path, tmp_path: Path):
    """ProtoMotions' SMPL walk (poselib: 24 bodies, its own skeleton) written as an AMASS file
    with a body model whose joints are that skeleton: our FK gives poselib's body positions."""
    from motionprior.motion.poselib import load_poselib

    clip = load_poselib(shared_data / "protomotions" / "smpl_humanoid_walk.npy")
    alias = {"L_Toe": "L_Foot", "R_Toe": "R_Foot", "Torso": "Spine1", "Spine": "Spine2",
             "Chest": "Spine3", "L_Thorax": "L_Collar", "R_Thorax": "R_Collar"}
    names = [alias.get(n, n) for n in clip.node_names]
    order = [names.index(n) for n in (*SMPL_BODY, "L_Hand", "R_Hand")]
    rest = np.zeros((24, 3))
    for j, p in enumerate(clip.parents):
        rest[j] = clip.local_translation[j] + (rest[p] if p >= 0 else 0.0)
    rest = rest[order]
    np.savez(tmp_path / "model.npz", J_regressor=np.eye(24), v_template=rest,
             shapedirs=np.zeros((24, 3, 1)),
             kintree_table=np.array([[-1, *SMPL_PARENTS[1:], 20, 21], list(range(24))]))
    poses = Q.quat_to_rotvec(clip.local_rotation[:, order]).reshape(clip.num_frames, 72)
    path = write_amass(tmp_path / "walk.npz", poses, clip.root_translation - rest[0],
                       np.zeros(16))
    src = amass_source(path, load_body_model(tmp_path / "model.npz"))
    positions, _ = clip.global_transforms()
    assert np.abs(src.positions - positions[:, order[:22]]).max() < 1e-9
    motion, report = load_clip(path, body_model=tmp_path / "model.npz")
    assert report.up_axis == "z" and report.unit == "m" and motion.num_frames == 511


@pytest.mark.parametrize("edit, words", [
    (lambda d: d.pop("trans"), "missing key 'trans'"),
    (lambda d: d.pop("mocap_framerate"), "missing key 'mocap_framerate'"),
    (lambda d: d.update(poses=d["poses"][:, :60]), "'poses' holds 60 values per frame"),
    (lambda d: d.update(trans=d["trans"][:3]), "'trans' must be (4, 3)"),
    (lambda d: d.update(poses=d["poses"] * np.nan), "'poses' holds NaN or inf"),
    (lambda d: d.update(mocap_framerate=np.array(-1.0)), "must be a frame rate"),
    (lambda d: d.update(poses=np.array(["x"] * 4)), "'poses' must be a 2-d numeric array"),
])
def test_malformed_amass_files(tmp_path: Path, edit, words):
    write_model(tmp_path / "model.npz")
    data = {"poses": np.zeros((4, 66)), "trans": np.zeros((4, 3)), "betas": np.zeros(10),
            "mocap_framerate": np.array(60.0)}
    data["poses"] = np.zeros((4, 66))
    edit(data)
    np.savez(tmp_path / "bad.npz", **data)
    with pytest.raises(MotionFileError) as err:
        load_clip(tmp_path / "bad.npz", body_model=tmp_path / "model.npz")
    assert str(err.value).startswith(str(tmp_path / "bad.npz")) and words in str(err.value)


def test_mismatched_body_models(tmp_path: Path):
    write_model(tmp_path / "model.npz")
    m = dict(np.load(tmp_path / "model.npz"))
    np.savez(tmp_path / "short.npz", **{**m, "v_template": m["v_template"][:10]})
    with pytest.raises(MotionFileError, match="body model shapes do not match"):
        load_body_model(tmp_path / "short.npz")
    kt = m["kintree_table"].copy()
    kt[0, 5] = 7  # a parent after its child
    np.savez(tmp_path / "loop.npz", **{**m, "kintree_table": kt})
    with pytest.raises(MotionFileError, match="parent must come before it"):
        load_body_model(tmp_path / "loop.npz")
    np.savez(tmp_path / "nope.npz", **{k: v for k, v in m.items() if k != "shapedirs"})
    with pytest.raises(MotionFileError, match="missing key 'shapedirs'"):
        load_body_model(tmp_path / "nope.npz")


def test_cli_needs_the_body_model_and_exits_2(tmp_path: Path, capsys):
    path = write_amass(tmp_path / "a.npz", np.zeros((3, 66)), np.zeros((3, 3)), np.zeros(10))
    assert main(["motion", "info", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [f"error: {path}: an AMASS file: pass its body model "
                                "(--body-model SMPL-H or SMPL-X .npz)"]
