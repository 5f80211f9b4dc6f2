"""The AMP/DeepMimic humanoid as a generated MJCF: 15 bodies, a free root, 28 hinges.

Numbers come from DeepMimic's `humanoid3d.txt` (skeleton, bodies) and `humanoid3d_ctrl.txt`
(PD gains), converted from DeepMimic's y-up frame (x forward, z right) to MuJoCo's z-up frame
(x forward, y left) by the rotation R = Rx(+90deg): (x, y, z)_dm -> (x, -z, y)_mj.
Every body frame is the R-image of its DeepMimic frame, so local rotations convert by
conjugation with R. Each DeepMimic ball joint becomes three hinges about the body's local
x, y, z axes, applied in that order (intrinsic x-y-z Euler angles).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Hinge:
    """One hinge DoF of the character."""

    name: str
    body: str
    axis: tuple[float, float, float]
    range: tuple[float, float]
    kp: float
    kd: float
    torque: float


@dataclass(frozen=True)
class BodySpec:
    """A rigid body: its parent, offset from the parent frame, and its one collision shape."""

    name: str
    parent: str | None
    pos: tuple[float, float, float]
    shape: str  # sphere | capsule | box
    size: tuple[float, ...]  # sphere: (r,); capsule: (r, z_from, z_to); box: half extents
    geom_pos: tuple[float, float, float]
    mass: float
    joint: str | None  # DeepMimic joint name whose rotation drives this body (None: welded)
    joint_type: str  # ball | hinge | fixed | free


# Bodies in MJCF tree order (depth-first), which fixes the qpos/qvel order.
BODIES: tuple[BodySpec, ...] = (
    BodySpec("pelvis", None, (0, 0, 0), "sphere", (0.09,), (0, 0, 0.07), 6.0, "root", "free"),
    BodySpec("torso", "pelvis", (0, 0, 0.236151), "sphere", (0.11,), (0, 0, 0.12), 14.0,
             "chest", "ball"),
    BodySpec("head", "torso", (0, 0, 0.223894), "sphere", (0.1025,), (0, 0, 0.175), 2.0,
             "neck", "ball"),
    BodySpec("right_upper_arm", "torso", (-0.02405, -0.18311, 0.2435), "capsule",
             (0.045, -0.05, -0.23), (0, 0, 0), 1.5, "right_shoulder", "ball"),
    BodySpec("right_lower_arm", "right_upper_arm", (0, 0, -0.274788), "capsule",
             (0.04, -0.0525, -0.1875), (0, 0, 0), 1.0, "right_elbow", "hinge"),
    BodySpec("right_hand", "right_lower_arm", (0, 0, -0.258947), "sphere", (0.04,), (0, 0, 0),
             0.5, "right_wrist", "fixed"),
    BodySpec("left_upper_arm", "torso", (-0.02405, 0.18311, 0.2435), "capsule",
             (0.045, -0.05, -0.23), (0, 0, 0), 1.5, "left_shoulder", "ball"),
    BodySpec("left_lower_arm", "left_upper_arm", (0, 0, -0.274788), "capsule",
             (0.04, -0.0525, -0.1875), (0, 0, 0), 1.0, "left_elbow", "hinge"),
    BodySpec("left_hand", "left_lower_arm", (0, 0, -0.258947), "sphere", (0.04,), (0, 0, 0),
             0.5, "left_wrist", "fixed"),
    BodySpec("right_thigh", "pelvis", (0, -0.084887, 0), "capsule", (0.055, -0.06, -0.36),
             (0, 0, 0), 4.5, "right_hip", "ball"),
    BodySpec("right_shin", "right_thigh", (0, 0, -0.421546), "capsule", (0.05, -0.045, -0.355),
             (0, 0, 0), 3.0, "right_knee", "hinge"),
    BodySpec("right_foot", "right_shin", (0, 0, -0.40987), "box", (0.0885, 0.045, 0.0275),
             (0.045, 0, -0.0225), 1.0, "right_ankle", "ball"),
    BodySpec("left_thigh", "pelvis", (0, 0.084887, 0), "capsule", (0.055, -0.06, -0.36),
             (0, 0, 0), 4.5, "left_hip", "ball"),
    BodySpec("left_shin", "left_thigh", (0, 0, -0.421546), "capsule", (0.05, -0.045, -0.355),
             (0, 0, 0), 3.0, "left_knee", "hinge"),
    BodySpec("left_foot", "left_shin", (0, 0, -0.40987), "box", (0.0885, 0.045, 0.0275),
             (0.045, 0, -0.0225), 1.0, "left_ankle", "ball"),
)

# DeepMimic limits (LimLow/High 0..2 in the DeepMimic frame), torque limit, Kp, Kd.
_DM_JOINTS: dict[str, tuple[tuple[tuple[float, float], ...], float, float, float]] = {
    "chest": (((-1.2, 1.2), (-1.2, 1.2), (-1.2, 1.2)), 200, 1000, 100),
    "neck": (((-1, 1), (-1, 1), (-1, 1)), 50, 100, 10),
    "right_hip": (((-1.2, 1.2), (-1, 1), (-1.57, 2.57)), 200, 500, 50),
    "right_knee": (((-3.14, 0),), 150, 500, 50),
    "right_ankle": (((-1, 1), (-1, 1), (-1.57, 1.57)), 90, 400, 40),
    "right_shoulder": (((-3.14, 0.5), (-1.5, 1.5), (-0.7, 3.14)), 100, 400, 40),
    "right_elbow": (((0, 3.14),), 60, 300, 30),
    "left_hip": (((-1.2, 1.2), (-1, 1), (-1.57, 2.57)), 200, 500, 50),
    "left_knee": (((-3.14, 0),), 150, 500, 50),
    "left_ankle": (((-1, 1), (-1, 1), (-1.57, 1.57)), 90, 400, 40),
    "left_shoulder": (((-0.5, 3.14), (-1.5, 1.5), (-0.7, 3.14)), 100, 400, 40),
    "left_elbow": (((0, 3.14),), 60, 300, 30),
}

# Axis of DeepMimic revolute joints (their local z) seen in the MuJoCo frame.
REVOLUTE_AXIS = (0.0, -1.0, 0.0)


def _hinges() -> tuple[Hinge, ...]:
    out: list[Hinge] = []
    for b in BODIES:
        if b.joint_type not in ("ball", "hinge"):
            continue
        lims, torque, kp, kd = _DM_JOINTS[b.joint]
        if b.joint_type == "hinge":
            out.append(Hinge(b.joint, b.name, REVOLUTE_AXIS, lims[0], kp, kd, torque))
            continue
        # mj x = dm x, mj y = -dm z, mj z = dm y
        (lx, hx), (ly, hy), (lz, hz) = lims
        for ax, axis, rng in (("x", (1.0, 0, 0), (lx, hx)), ("y", (0, 1.0, 0), (-hz, -lz)),
                              ("z", (0, 0, 1.0), (ly, hy))):
            out.append(Hinge(f"{b.joint}_{ax}", b.name, axis, rng, kp, kd, torque))
    return tuple(out)


HINGES: tuple[Hinge, ...] = _hinges()
BODY_NAMES: tuple[str, ...] = tuple(b.name for b in BODIES)
NUM_DOF = len(HINGES)  # 28
# hands and feet: AMP's key bodies, and the bodies at DeepMimic's end effectors (wrists, ankles)
KEY_BODIES: tuple[str, ...] = ("right_hand", "left_hand", "right_foot", "left_foot")
FOOT_BODIES: tuple[str, ...] = ("right_foot", "left_foot")
# humanoid3d.txt's per-joint "DiffWeight": DeepMimic's imitation reward weights each joint's
# pose and velocity error by these, normalised to sum 1 (the wrists, weight 0, are welded here).
DIFF_WEIGHTS: dict[str, float] = {
    "root": 1.0, "chest": 0.5, "neck": 0.3, "right_hip": 0.5, "right_knee": 0.3,
    "right_ankle": 0.2, "right_shoulder": 0.3, "right_elbow": 0.2, "right_wrist": 0.0,
    "left_hip": 0.5, "left_knee": 0.3, "left_ankle": 0.2, "left_shoulder": 0.3,
    "left_elbow": 0.2, "left_wrist": 0.0,
}
# DeepMimic joint order of a motion frame (after root), with the number of values each has.
DEEPMIMIC_FRAME_JOINTS: tuple[tuple[str, int], ...] = (
    ("chest", 4), ("neck", 4), ("right_hip", 4), ("right_knee", 1), ("right_ankle", 4),
    ("right_shoulder", 4), ("right_elbow", 1), ("left_hip", 4), ("left_knee", 1),
    ("left_ankle", 4), ("left_shoulder", 4), ("left_elbow", 1),
)
DEFAULT_ROOT_HEIGHT = 0.89
TOTAL_MASS = sum(b.mass for b in BODIES)


def dof_slices() -> dict[str, slice]:
    """Slice of the 28-vector of hinge angles for each DeepMimic joint (3 for ball, 1 hinge)."""
    out: dict[str, slice] = {}
    i = 0
    for b in BODIES:
        n = {"ball": 3, "hinge": 1}.get(b.joint_type, 0)
        if n:
            out[b.joint] = slice(i, i + n)
            i += n
    return out


def joint_ranges() -> np.ndarray:
    """(28, 2) lower/upper hinge limits in radians."""
    return np.array([h.range for h in HINGES], dtype=np.float64)


def pd_offset_scale() -> tuple[np.ndarray, np.ndarray]:
    """Action -> PD target map, target = offset + action * scale (IsaacGymEnvs' AMP scheme).

    Ball-joint hinges are centred on zero with a symmetric scale of 1.2 x their largest limit
    (capped at pi), so a zero action is the upright default pose; knees and elbows span
    1.4 x their range around its middle.
    """
    offset, scale = np.zeros(NUM_DOF), np.zeros(NUM_DOF)
    for i, h in enumerate(HINGES):
        lo, hi = h.range
        if h.axis == REVOLUTE_AXIS:
            offset[i], scale[i] = 0.5 * (lo + hi), 0.7 * (hi - lo)
        else:
            offset[i], scale[i] = 0.0, min(1.2 * max(abs(lo), abs(hi)), np.pi)
    return offset, scale


def _fmt(v: tuple[float, ...] | np.ndarray) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


def _geom_xml(b: BodySpec) -> str:
    common = (f'name="{b.name}_geom" mass="{b.mass}" contype="1" conaffinity="0" '
              f'rgba="0.47 0.55 0.69 1"')
    if b.shape == "sphere":
        return f'<geom type="sphere" size="{b.size[0]}" pos="{_fmt(b.geom_pos)}" {common}/>'
    if b.shape == "capsule":
        r, z0, z1 = b.size
        return f'<geom type="capsule" size="{r}" fromto="0 0 {z0} 0 0 {z1}" {common}/>'
    return f'<geom type="box" size="{_fmt(b.size)}" pos="{_fmt(b.geom_pos)}" {common}/>'


def _body_xml(name: str, indent: int) -> str:
    b = next(x for x in BODIES if x.name == name)
    pad = " " * indent
    lines = [f'{pad}<body name="{b.name}" pos="{_fmt(b.pos)}">']
    if b.joint_type == "free":
        lines.append(f'{pad}  <freejoint name="root"/>')
    for h in HINGES:
        if h.body == b.name:
            lines.append(f'{pad}  <joint name="{h.name}" type="hinge" axis="{_fmt(h.axis)}" '
                         f'range="{_fmt(h.range)}"/>')
    lines.append(f"{pad}  {_geom_xml(b)}")
    for child in BODIES:
        if child.parent == b.name:
            lines.append(_body_xml(child.name, indent + 2))
    lines.append(f"{pad}</body>")
    return "\n".join(lines)


def mjcf(timestep: float = 1.0 / 120.0, armature: float = 0.05) -> str:
    """The character's MJCF text: z-up, metres, ground plane, PD position actuators."""
    actuators = "\n".join(
        f'    <position name="{h.name}" joint="{h.name}" kp="{h.kp}" kv="{h.kd}" '
        f'forcelimited="true" forcerange="{-h.torque} {h.torque}"/>'
        for h in HINGES
    )
    # One contact sensor per non-foot body: early termination when any of them touches ground.
    sensors = "\n".join(
        f'    <contact name="ground_{b.name}" body1="{b.name}" geom2="floor" data="found" '
        f'num="1"/>'
        for b in BODIES if b.name not in FOOT_BODIES
    )
    return f"""<mujoco model="humanoid28">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast" iterations="20" ls_iterations="10"/>
  <default>
    <joint armature="{armature}" limited="true" damping="0"/>
    <geom friction="0.9 0.005 0.0001" condim="3"/>
  </default>
  <visual><global offwidth="1920" offheight="1080"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".2 .3 .4" rgb2=".3 .4 .5"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
  </asset>
  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.1" material="grid" contype="0"
          conaffinity="1"/>
{_body_xml("pelvis", 4).replace('pos="0 0 0">', f'pos="0 0 {DEFAULT_ROOT_HEIGHT}">', 1)}
  </worldbody>
  <actuator>
{actuators}
  </actuator>
  <sensor>
{sensors}
  </sensor>
</mujoco>
"""


def build_model(timestep: float = 1.0 / 120.0):
    """Compile the character into an `mujoco.MjModel`."""
    import mujoco  # the character's numbers are usable without the simulator

    return mujoco.MjModel.from_xml_string(mjcf(timestep))
