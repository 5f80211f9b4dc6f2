"""Key points shared by humanoid28 and source skeletons, and the source skeletons we know.

A key point is a point of humanoid28 (a body's frame origin, i.e. its joint, or a site) and,
for each source skeleton, the source joint (or the midpoint of two joints) at the same place.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class KeyPoint:
    name: str
    body: str  # humanoid28 body the point is attached to
    offset: tuple[float, float, float]  # in that body's frame (zero: its joint)
    weight: float  # IK position cost


# Legs carry the gait and the contacts, so they weigh most; the upper body's proportions
# differ most between skeletons, so it may give way. Pelvis, torso and head also copy their
# source segment's orientation (ORIENTATION_COST): positions alone would tilt the pelvis by
# wherever the source skeleton puts its spine joints.
KEY_POINTS: tuple[KeyPoint, ...] = (
    KeyPoint("pelvis", "pelvis", (0, 0, 0), 1.0),
    KeyPoint("right_hip", "right_thigh", (0, 0, 0), 1.0),
    KeyPoint("left_hip", "left_thigh", (0, 0, 0), 1.0),
    KeyPoint("right_knee", "right_shin", (0, 0, 0), 1.0),
    KeyPoint("left_knee", "left_shin", (0, 0, 0), 1.0),
    KeyPoint("right_ankle", "right_foot", (0, 0, 0), 1.0),
    KeyPoint("left_ankle", "left_foot", (0, 0, 0), 1.0),
    KeyPoint("right_toe", "right_foot", (0.11, 0, -0.025), 0.5),
    KeyPoint("left_toe", "left_foot", (0.11, 0, -0.025), 0.5),
    KeyPoint("chest", "torso", (0, 0, 0), 0.5),
    KeyPoint("neck", "head", (0, 0, 0), 0.3),
    KeyPoint("head", "head", (0, 0, 0.08), 0.1),
    KeyPoint("right_shoulder", "right_upper_arm", (0, 0, 0), 0.5),
    KeyPoint("left_shoulder", "left_upper_arm", (0, 0, 0), 0.5),
    KeyPoint("right_elbow", "right_lower_arm", (0, 0, 0), 0.5),
    KeyPoint("left_elbow", "left_lower_arm", (0, 0, 0), 0.5),
    KeyPoint("right_wrist", "right_hand", (0, 0, 0), 0.5),
    KeyPoint("left_wrist", "left_hand", (0, 0, 0), 0.5),
)
KEY_NAMES: tuple[str, ...] = tuple(k.name for k in KEY_POINTS)
ORIENTATION_COST: dict[str, float] = {"pelvis": 0.5, "torso": 0.5, "head": 0.1}  # per rad
# How each key point's target follows from its parent's, on humanoid28's proportions: a body
# name means "rigidly in that (oriented) body", "bone" means "along the source's bone
# direction, at humanoid28's bone length". The pelvis is the root (the source's, scaled).
CHAIN: dict[str, tuple[str, str]] = {
    "right_hip": ("pelvis", "pelvis"), "left_hip": ("pelvis", "pelvis"),
    "right_knee": ("right_hip", "bone"), "left_knee": ("left_hip", "bone"),
    "right_ankle": ("right_knee", "bone"), "left_ankle": ("left_knee", "bone"),
    "right_toe": ("right_ankle", "bone"), "left_toe": ("left_ankle", "bone"),
    "chest": ("pelvis", "pelvis"), "neck": ("chest", "torso"), "head": ("neck", "head"),
    "right_shoulder": ("chest", "torso"), "left_shoulder": ("chest", "torso"),
    "right_elbow": ("right_shoulder", "bone"), "left_elbow": ("left_shoulder", "bone"),
    "right_wrist": ("right_elbow", "bone"), "left_wrist": ("left_elbow", "bone"),
}
LEG = (("right_hip", "right_knee"), ("right_knee", "right_ankle"), ("left_hip", "left_knee"),
       ("left_knee", "left_ankle"))


@dataclass(frozen=True)
class SourceMap:
    """Where each key point lies on a source skeleton: one joint name, or two (midpoint); and
    which source joint's orientation each oriented humanoid28 body copies."""

    name: str
    points: dict[str, tuple[str, ...]]
    frames: dict[str, str]  # humanoid28 body -> source joint

    def joints(self) -> set[str]:
        return {j for js in self.points.values() for j in js} | set(self.frames.values())

    def key_positions(self, names: tuple[str, ...], positions: np.ndarray) -> np.ndarray:
        """(T, J, 3) source joint positions -> (T, K, 3) key points in KEY_POINTS order."""
        index = {n: i for i, n in enumerate(names)}
        return np.stack([positions[:, [index[j] for j in self.points[k]]].mean(1)
                         for k in KEY_NAMES], 1)


def _sided(common: dict[str, tuple[str, ...]], sides: dict[str, tuple[str, str]]
           ) -> dict[str, tuple[str, ...]]:
    out = dict(common)
    for key, (right, left) in sides.items():
        out[f"right_{key}"], out[f"left_{key}"] = (right,), (left,)
    return out


# CMU BVH (the 31-joint conversion: Hips, LeftUpLeg, ..., as in cmu-mocap's 07_01.bvh)
CMU = SourceMap("cmu", _sided(
    {"pelvis": ("LeftUpLeg", "RightUpLeg"), "chest": ("Spine",), "neck": ("Neck1",),
     "head": ("Head",)},
    {"hip": ("RightUpLeg", "LeftUpLeg"), "knee": ("RightLeg", "LeftLeg"),
     "ankle": ("RightFoot", "LeftFoot"), "toe": ("RightToeBase", "LeftToeBase"),
     "shoulder": ("RightArm", "LeftArm"), "elbow": ("RightForeArm", "LeftForeArm"),
     "wrist": ("RightHand", "LeftHand")}),
    {"pelvis": "Hips", "torso": "Spine1", "head": "Head"})
# the same 31-joint CMU tree under the 3ds Max-friendly names (LeftHip, Chest2, lowerneck, ...)
CMU_MAX = SourceMap("cmu-3dsmax", _sided(
    {"pelvis": ("LeftHip", "RightHip"), "chest": ("Chest",), "neck": ("Neck",),
     "head": ("Head",)},
    {"hip": ("RightHip", "LeftHip"), "knee": ("RightKnee", "LeftKnee"),
     "ankle": ("RightAnkle", "LeftAnkle"), "toe": ("RightToe", "LeftToe"),
     "shoulder": ("RightShoulder", "LeftShoulder"), "elbow": ("RightElbow", "LeftElbow"),
     "wrist": ("RightWrist", "LeftWrist")}),
    {"pelvis": "Hips", "torso": "Chest2", "head": "Head"})
# SMPL's body joints (AMASS: SMPL-H, SMPL-X; `retarget.amass.SMPL_BODY`)
SMPL = SourceMap("smpl", _sided(
    {"pelvis": ("L_Hip", "R_Hip"), "chest": ("Spine2",), "neck": ("Neck",), "head": ("Head",)},
    {"hip": ("R_Hip", "L_Hip"), "knee": ("R_Knee", "L_Knee"), "ankle": ("R_Ankle", "L_Ankle"),
     "toe": ("R_Foot", "L_Foot"), "shoulder": ("R_Shoulder", "L_Shoulder"),
     "elbow": ("R_Elbow", "L_Elbow"), "wrist": ("R_Wrist", "L_Wrist")}),
    {"pelvis": "Pelvis", "torso": "Spine3", "head": "Head"})
SOURCE_MAPS: tuple[SourceMap, ...] = (CMU, CMU_MAX, SMPL)


def detect_map(names: tuple[str, ...]) -> SourceMap | None:
    """The known source skeleton whose joints are all among `names` (None: unknown)."""
    have = set(names)
    return next((m for m in SOURCE_MAPS if m.joints() <= have), None)
