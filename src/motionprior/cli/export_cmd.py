"""`motionprior motion export`: a clip, or a policy's rollout, as BVH on humanoid28."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import tyro

from motionprior.motion.errors import MotionFileError


@dataclass(frozen=True)
class ExportArgs:
    """Write a clip, or a policy's rollout on its first clip, as BVH on the humanoid28
    skeleton (y up; hinges folded into per-joint Euler channels), for Blender and game
    engines. The file is written only once everything succeeded."""

    target: Annotated[tyro.conf.Positional[str], tyro.conf.arg(metavar="CLIP|RUN")]
    """A clip (built-in name or file, BVH included) or a run folder / .pt checkpoint."""
    out: Annotated[Path, tyro.conf.arg(aliases=("-o",))]
    """Output .bvh file (its folder must exist)."""
    seconds: float | None = None
    """Length of a policy rollout (default 10 s); a clip is written whole."""
    unit: Literal["m", "cm"] = "m"
    """Length unit of the file."""
    fps: float | None = None
    """Frame rate (default: the clip's own; a policy's control rate)."""
    scale: float | None = None
    """BVH input: metres per file unit (default: detected)."""
    body_model: Path | None = None
    """AMASS input: its SMPL-H / SMPL-X body model (.npz)."""


def frames(args: ExportArgs) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Root positions, root quaternions, hinge angles and frame rate of what to export."""
    from motionprior.motion.motion import interpolate
    from motionprior.sim.kinematics import split_qpos
    from motionprior.viz import playback as P

    if P.is_policy(args.target):
        src = P.PolicySource(Path(args.target))
        fps = args.fps or src.cfg.env.policy_hz
        pb = src.playback(0, fps, 10.0 if args.seconds is None else args.seconds)
        return (*split_qpos(pb.qpos[:, 0]), fps)
    from motionprior.retarget.load import load_clip

    motion, _ = load_clip(args.target, args.scale, args.body_model)
    if args.fps is None:
        return motion.root_pos, motion.root_quat, motion.joint_pos, float(motion.fps)
    s = interpolate(motion, np.arange(0.0, motion.duration + 1e-9, 1.0 / args.fps))
    return s["root_pos"], s["root_quat"], s["joint_pos"], float(args.fps)


def export(args: ExportArgs) -> str:
    from motionprior.motion.bvh import format_bvh
    from motionprior.motion.bvh_humanoid28 import to_bvh

    if args.out.suffix.lower() != ".bvh":
        raise MotionFileError(args.out, "output must be a .bvh file")
    if not args.out.parent.is_dir():
        raise MotionFileError(args.out, "output folder does not exist")
    if (args.seconds is not None and args.seconds <= 0) or (args.fps is not None
                                                            and args.fps <= 0):
        raise MotionFileError(args.out, "--seconds and --fps must be positive")
    root_pos, root_quat, joint_pos, fps = frames(args)
    text = format_bvh(to_bvh(root_pos, root_quat, joint_pos, fps, args.unit))
    tmp = args.out.with_name(args.out.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, args.out)
    return (f"wrote {args.out}: {len(root_pos)} frames at {fps:.4g} fps, 15 joints, "
            f"unit {args.unit}")
