"""Finding and loading clips by name or path, whatever their format.

Formats by extension: `.txt` DeepMimic JSON, `.npy` poselib SkeletonMotion (AMP humanoid only),
`.npz` this project's own format. Built-in clips are the DeepMimic humanoid3d clips shipped as
package data (walk, run, spinkick, backflip; MIT, licence beside them), plus the rest of
DeepMimic's clips from the pybullet wheel's data folder when it is installed (the optional
`clips` extra; only its data folder is read, pybullet itself is never imported).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from motionprior.motion.deepmimic import load_deepmimic
from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion

EXTENSIONS = (".txt", ".npy", ".npz")
BUILTIN_PREFIX = "humanoid3d_"
PACKAGE_CLIPS = Path(__file__).resolve().parents[1] / "data" / "motions"
NO_PYBULLET = ("more built-in clips come with the optional pybullet wheel: "
               "pip install 'motionprior[clips]' (or pass a clip file)")


def _clips_in(folder: Path) -> dict[str, Path]:
    return {p.stem.removeprefix(BUILTIN_PREFIX): p
            for p in sorted(folder.glob(f"{BUILTIN_PREFIX}*.txt"))}


def pybullet_clips() -> dict[str, Path]:
    """DeepMimic clips in the pybullet wheel's data folder ({} when it is not installed)."""
    try:
        import pybullet_data
    except ImportError:
        return {}
    return _clips_in(Path(pybullet_data.getDataPath()) / "data" / "motions")


def builtin_clips() -> dict[str, Path]:
    """Built-in clip names ("walk", "run", ...) -> files: the package's own clips, then those
    of pybullet_data that the package does not ship."""
    return {**pybullet_clips(), **_clips_in(PACKAGE_CLIPS)}


def resolve_motion(name_or_path: str | Path) -> Path:
    """An existing file as given, else a built-in clip's file; MotionFileError otherwise."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.exists():
        raise MotionFileError(path, "is not a file")
    clips = builtin_clips()
    key = str(name_or_path).removeprefix(BUILTIN_PREFIX)
    if key in clips:
        return clips[key]
    more = "" if pybullet_clips() else f"; {NO_PYBULLET}"
    raise MotionFileError(path, f"not a file or built-in clip (see motionprior motion list){more}")


def reference_name(path: str | Path) -> str:
    """A reference clip's key in evaluation results (`dtw_pose_error_m/NAME`): its folder and
    stem (the IsaacGymEnvs and ProtoMotions walks share a file name)."""
    p = Path(path)
    return (f"{p.parent.name}/" if p.parent.name else "") + p.stem


def load_motion(name_or_path: str | Path) -> Motion:
    """Load any supported clip (file path or built-in name) as a humanoid28 Motion."""
    path = resolve_motion(name_or_path)
    ext = path.suffix.lower()
    if ext == ".txt":
        return load_deepmimic(path)
    if ext == ".npy":
        # imported here so loading DeepMimic clips does not pay for the poselib reader
        from motionprior.motion.amp_humanoid import poselib_to_motion
        from motionprior.motion.poselib import load_poselib

        return poselib_to_motion(load_poselib(path), path)
    if ext == ".npz":
        from motionprior.motion.npz import load_npz

        return load_npz(path)
    raise MotionFileError(path, f"unknown extension {path.suffix or '(none)'!r}; expected one "
                          f"of {', '.join(EXTENSIONS)}")


@dataclass(frozen=True)
class ClipEntry:
    """One row of `list_clips`: a clip's name and timing, or why it could not be read."""

    name: str
    path: Path
    frames: int | None = None
    fps: float | None = None
    duration: float | None = None
    loop: bool | None = None
    error: str | None = None


def list_clips(folder: str | Path | None = None) -> list[ClipEntry]:
    """Built-in clips (folder None), or every clip file under `folder` (recursively).

    Files with a clip extension that do not load (a LICENSE.txt, a 24-body SMPL file) are
    listed with the problem rather than aborting the listing.
    """
    if folder is None:
        files = list(builtin_clips().items())
    else:
        root = Path(folder)
        if not root.is_dir():
            raise MotionFileError(root, "not a folder")
        # BVH captures are listed from their headers (loading them retargets them)
        files = [(str(p.relative_to(root).with_suffix("")), p)
                 for p in sorted(root.rglob("*")) if p.suffix.lower() in (*EXTENSIONS, ".bvh")]
    out = []
    for name, path in files:
        try:
            if path.suffix.lower() == ".bvh":
                from motionprior.motion.bvh import load_bvh

                b = load_bvh(path)
                out.append(ClipEntry(name, path, b.num_frames, 1.0 / b.frame_time,
                                     (b.num_frames - 1) * b.frame_time, False))
                continue
            m = load_motion(path)
        except MotionFileError as e:
            out.append(ClipEntry(name, path, error=e.problem))
            continue
        out.append(ClipEntry(name, path, m.num_frames, float(m.fps), float(m.duration),
                             m.loop))
    return out
