"""`data build`: convert a manifest's clips once (retargeting captures), trim, mirror, split,
check their health, and pack them with a per-clip report."""

from __future__ import annotations

import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from motionprior.datasets.manifest import ClipSpec, Manifest, read_dataset_manifest
from motionprior.motion import health
from motionprior.motion.dataset import Dataset
from motionprior.motion.errors import MotionFileError
from motionprior.motion.mirror import mirror
from motionprior.motion.motion import Motion
from motionprior.retarget.load import load_clip
from motionprior.sim.kinematics import with_kinematics


def trim(motion: Motion, start: float, end: float | None) -> Motion:
    """Frames from `start` to `end` seconds (None: the last); no longer a loop."""
    a = int(round(start * motion.fps))
    b = motion.num_frames if end is None else min(int(round(end * motion.fps)) + 1,
                                                   motion.num_frames)
    if b - a < 2:
        raise ValueError(f"trim [{start}, {end}] s keeps {max(b - a, 0)} frames of "
                         f"{motion.num_frames}; at least 2 are needed")
    until = "end" if end is None else f"{end:g}"
    return motion.with_frames(root_pos=motion.root_pos[a:b], root_quat=motion.root_quat[a:b],
                              joint_pos=motion.joint_pos[a:b], loop=False,
                              fixes=(*motion.fixes, f"trim {start:g}-{until} s"))


def drawn_split(name: str, fraction: float, seed: int) -> str:
    """test with probability `fraction`, by a hash of the clip's name (stable per clip)."""
    u = zlib.crc32(f"{seed}:{name}".encode()) / 2**32
    return "test" if u < fraction else "train"


def clip_name(spec: ClipSpec, root: Path) -> str:
    p = Path(spec.source)
    try:
        return str(p.relative_to(root).with_suffix(""))
    except ValueError:
        return p.stem.removeprefix("humanoid3d_")


def _row(motion: Motion, spec: ClipSpec, split: str, retarget) -> dict[str, object]:
    fk = with_kinematics(motion)
    report = health.inspect(fk)
    s = motion.summary()
    row = {"name": motion.name, "source": spec.source, "frames": s["frames"],
           "fps": s["fps"], "duration_s": s["duration_s"], "speed_mps": s["mean_root_speed_mps"],
           "weight": spec.weight, "split": split, "mirror": spec.mirror,
           "findings": health.findings(report, motion.fps)}
    if retarget is not None:
        row["retarget"] = {"skeleton": retarget.source_skeleton, "unit": retarget.unit,
                           "leg_scale": round(retarget.leg_scale, 4),
                           "residual_mean_m": retarget.residual_mean_m,
                           "residual_max_m": retarget.residual_max_m,
                           "proportion_mean_m": round(retarget.proportion_mean_m, 4),
                           "max_joint_step_rad": round(retarget.max_joint_step_rad, 4),
                           "dropped_first_frame": retarget.dropped_first_frame}
    return row


def build(manifest: Manifest, advance: Callable[[str], None] | None = None) -> Dataset:
    """The packed dataset. A clip that cannot be read or trimmed is skipped, with its reason
    in the report; a manifest whose every clip is skipped is an error."""
    root = manifest.root
    motions, weights, splits, rows = [], [], [], []
    for spec in manifest.clips:
        name = clip_name(spec, root)
        if advance is not None:
            advance(name)
        try:
            motion, retarget = load_clip(spec.source, spec.scale, manifest.body_model)
            motion = motion.with_frames(name=name)
            if spec.trim is not None:
                motion = trim(motion, *spec.trim)
            if spec.ground is not None:
                motion = health.ground(with_kinematics(motion), spec.ground).with_frames()
        except (MotionFileError, ValueError) as e:
            problem = e.problem if isinstance(e, MotionFileError) else str(e)
            rows.append({"name": name, "source": spec.source, "skipped": problem})
            continue
        split = spec.split or drawn_split(name, manifest.test_fraction, manifest.seed)
        for m in (motion, mirror(motion)) if spec.mirror else (motion,):
            motions.append(m)
            weights.append(spec.weight)
            splits.append(split)
        rows.append(_row(motion, spec, split, retarget))
    if not motions:
        raise MotionFileError(manifest.path, "every clip was skipped: "
                              + "; ".join(f"{r['name']}: {r['skipped']}" for r in rows))
    if not any(w > 0 for w, s in zip(weights, splits, strict=True) if s == "train"):
        raise MotionFileError(manifest.path, "no train clip with a positive weight")
    return Dataset(tuple(motions), tuple(weights), tuple(splits),
                   {"manifest": str(manifest.path), "clips": rows})


def build_manifest(path: str | Path) -> Dataset:
    """A dataset manifest built in memory for training, evaluation or viewing, strictly: a
    clip that `build` would skip (unreadable, a trim past its end) is an error naming it."""
    data = build(read_dataset_manifest(path))
    skipped = [r for r in data.report["clips"] if "skipped" in r]
    if skipped:
        raise MotionFileError(path, f"clip {skipped[0]['name']}: {skipped[0]['skipped']}")
    return data


def stats(data: Dataset) -> dict[str, object]:
    """Totals per split: clips, frames, seconds, weight, mean speed (duration-weighted)."""
    out: dict[str, object] = {}
    for split in ("train", "test"):
        ms, ws = data.select(split)
        secs = np.array([m.duration for m in ms])
        speed = np.array([m.summary()["mean_root_speed_mps"] for m in ms])
        out[split] = {"clips": len(ms), "frames": int(sum(m.num_frames for m in ms)),
                      "seconds": round(float(secs.sum()), 2), "weight": round(sum(ws), 4),
                      "mean_speed_mps": round(float((speed * secs).sum() / secs.sum()), 3)
                      if len(ms) else None}
    out["skipped"] = [r for r in data.report.get("clips", []) if "skipped" in r]
    return out
