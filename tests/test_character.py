"""The humanoid28 MJCF: sizes, masses, PD actuators, contacts, integrator, and its forward
kinematics against an independent FK of the DeepMimic skeleton in DeepMimic's own frame."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from motionprior.characters import humanoid28 as H
from motionprior.motion.io import load_motion, resolve_motion
from motionprior.sim.kinematics import with_kinematics


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return H.build_model()


def _name(model: mujoco.MjModel, kind: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, kind, i)


def test_sizes_and_integrator(model):
    assert (model.nq, model.nv, model.nu) == (35, 34, 28)
    assert model.nbody == 16  # 15 bodies + world
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.timestep == pytest.approx(1.0 / 120.0)


def test_total_mass_matches_deepmimic_spec(model):
    # humanoid3d.txt body masses: 6 + 14 + 2 + 2 * (1.5 + 1 + 0.5) + 2 * (4.5 + 3 + 1) = 45 kg
    assert model.body_mass.sum() == pytest.approx(45.0, rel=0.02)


def test_actuators_are_the_hinges_pd_numbers(model):
    assert model.nu == len(H.HINGES)
    for i, h in enumerate(H.HINGES):
        assert _name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) == h.name
        assert _name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[i, 0]) == h.name
        # position actuator: force = kp (ctrl - q) - kv qdot
        assert model.actuator_gainprm[i, 0] == pytest.approx(h.kp)
        assert model.actuator_biasprm[i, 1] == pytest.approx(-h.kp)
        assert model.actuator_biasprm[i, 2] == pytest.approx(-h.kd)
        assert model.actuator_forcelimited[i]
        np.testing.assert_allclose(model.actuator_forcerange[i], [-h.torque, h.torque])
        j = model.actuator_trnid[i, 0]
        np.testing.assert_allclose(model.jnt_range[j], h.range)
        np.testing.assert_allclose(model.jnt_axis[j], h.axis)


def test_no_self_collision(model):
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    robot = [g for g in range(model.ngeom) if g != floor]
    assert len(robot) == 15
    assert model.npair == 0  # explicit pairs would bypass the contype/conaffinity filter

    def collide(a: int, b: int) -> bool:
        return bool(model.geom_contype[a] & model.geom_conaffinity[b]
                    or model.geom_contype[b] & model.geom_conaffinity[a])

    assert not any(collide(a, b) for a in robot for b in robot if a < b)
    assert all(collide(g, floor) for g in robot)
    # crossed legs overlap the thighs: a copy of the MJCF with robot-robot filtering lifted
    # finds that contact, the character does not
    s = H.dof_slices()

    def robot_contacts(m: mujoco.MjModel) -> set[tuple[int, int]]:
        data = mujoco.MjData(m)
        data.qpos[2] = 3.0  # in the air: no floor contacts
        data.qpos[7:][s["right_hip"]] = [0.4, 0.0, 0.0]
        data.qpos[7:][s["left_hip"]] = [-0.4, 0.0, 0.0]
        mujoco.mj_forward(m, data)
        return {(data.contact.geom1[i], data.contact.geom2[i]) for i in range(data.ncon)}

    xml = H.mjcf()
    assert 'contype="1" conaffinity="0"' in xml
    permissive = mujoco.MjModel.from_xml_string(
        xml.replace('contype="1" conaffinity="0"', 'contype="1" conaffinity="1"'))
    assert robot_contacts(permissive)
    assert robot_contacts(model) == set()


def test_stands_in_default_pose_under_pd(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetData(model, data)
    for _ in range(600):  # 5 s at 120 Hz
        data.ctrl[:] = 0.0  # PD targets = default joint angles
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos))
    assert data.qpos[2] > 0.8
    assert np.all(data.sensordata == 0)  # no non-foot body on the ground


# DeepMimic humanoid3d.txt skeleton: name, parent, AttachX/Y/Z (y-up, z to the right), and the
# MJCF body it drives. Written out here, not taken from humanoid28, so the check is independent.
_DM_SKELETON = (
    ("root", None, (0.0, 0.0, 0.0), "pelvis"),
    ("chest", "root", (0.0, 0.236151, 0.0), "torso"),
    ("neck", "chest", (0.0, 0.223894, 0.0), "head"),
    ("right_hip", "root", (0.0, 0.0, 0.084887), "right_thigh"),
    ("right_knee", "right_hip", (0.0, -0.421546, 0.0), "right_shin"),
    ("right_ankle", "right_knee", (0.0, -0.40987, 0.0), "right_foot"),
    ("right_shoulder", "chest", (-0.02405, 0.2435, 0.18311), "right_upper_arm"),
    ("right_elbow", "right_shoulder", (0.0, -0.274788, 0.0), "right_lower_arm"),
    ("right_wrist", "right_elbow", (0.0, -0.258947, 0.0), "right_hand"),
    ("left_hip", "root", (0.0, 0.0, -0.084887), "left_thigh"),
    ("left_knee", "left_hip", (0.0, -0.421546, 0.0), "left_shin"),
    ("left_ankle", "left_knee", (0.0, -0.40987, 0.0), "left_foot"),
    ("left_shoulder", "chest", (-0.02405, 0.2435, -0.18311), "left_upper_arm"),
    ("left_elbow", "left_shoulder", (0.0, -0.274788, 0.0), "left_lower_arm"),
    ("left_wrist", "left_elbow", (0.0, -0.258947, 0.0), "left_hand"),
)
# Frame layout after [duration, root pos (3), root quat (4)]: DeepMimic's joint order, with
# a quaternion (w, x, y, z) per spherical joint and one angle per revolute joint.
_DM_FRAME = (("chest", 4), ("neck", 4), ("right_hip", 4), ("right_knee", 1),
             ("right_ankle", 4), ("right_shoulder", 4), ("right_elbow", 1), ("left_hip", 4),
             ("left_knee", 1), ("left_ankle", 4), ("left_shoulder", 4), ("left_elbow", 1))


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    """(T, 4) w-x-y-z -> (T, 3, 3), normalising first as DeepMimic does."""
    w, x, y, z = (q / np.linalg.norm(q, axis=-1, keepdims=True)).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def _rot_z(angle: np.ndarray) -> np.ndarray:
    c, s, o, i = np.cos(angle), np.sin(angle), np.zeros_like(angle), np.ones_like(angle)
    return np.stack([np.stack([c, -s, o], -1), np.stack([s, c, o], -1),
                     np.stack([o, o, i], -1)], -2)


def _deepmimic_fk(frames: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World joint positions and rotations (y-up) of every skeleton joint, per frame."""
    local: dict[str, np.ndarray] = {}
    col = 8
    for joint, width in _DM_FRAME:
        vals = frames[:, col:col + width]
        col += width
        local[joint] = _quat_matrix(vals) if width == 4 else _rot_z(vals[:, 0])
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {
        "root": (frames[:, 1:4], _quat_matrix(frames[:, 4:8]))}
    for joint, parent, attach, _ in _DM_SKELETON[1:]:
        ppos, prot = out[parent]
        pos = ppos + prot @ np.asarray(attach)
        rot = prot @ local[joint] if joint in local else prot  # wrists are fixed
        out[joint] = (pos, rot)
    return out


def test_fk_of_deepmimic_walk_matches_independent_fk(model):
    """Conversion (y-up -> z-up, ball joints -> x-y-z hinges, revolute joints about DeepMimic
    local z) and the MJCF tree, end to end: every body where DeepMimic puts its joint."""
    path = resolve_motion("walk")
    frames = np.asarray(json.loads(path.read_text())["Frames"], dtype=np.float64)
    motion = with_kinematics(load_motion("walk"), model)
    assert motion.fixes == () and motion.num_frames == len(frames)  # frames map one to one
    fk = _deepmimic_fk(frames)
    r = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # Rx(+90 deg): y-up -> z-up
    np.testing.assert_allclose(r @ [0, 1.0, 0], [0, 0, 1.0])
    body_rot = _quat_matrix(motion.body_quat.reshape(-1, 4)).reshape(-1, 15, 3, 3)
    for joint, _, _, body in _DM_SKELETON:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body) - 1  # world dropped
        pos, rot = fk[joint]
        np.testing.assert_allclose(motion.body_pos[:, b], pos @ r.T, atol=1e-5, err_msg=joint)
        # every MJCF body frame is the R-image of its DeepMimic frame
        np.testing.assert_allclose(body_rot[:, b], r @ rot @ r.T, atol=1e-5, err_msg=joint)


def test_diff_weights_are_deepmimics(shared_data):
    """The tracking reward's joint weights and end effectors are humanoid3d.txt's: its
    DiffWeight per joint, and the bodies at its IsEndEffector joints are the key bodies."""
    skeleton = json.loads((shared_data / "deepmimic" / "characters" / "humanoid3d.txt")
                          .read_text())["Skeleton"]["Joints"]
    assert {j["Name"]: float(j["DiffWeight"]) for j in skeleton} == H.DIFF_WEIGHTS
    drives = {b.joint: b.name for b in H.BODIES}
    ends = {drives[j["Name"]] for j in skeleton if j["IsEndEffector"]}
    assert ends == set(H.KEY_BODIES)
