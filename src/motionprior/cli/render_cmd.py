"""`motionprior render`: an mp4 (or GIF) of a clip or of a policy with its reference ghost."""

from __future__ import annotations

import inspect
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import tyro

from motionprior.viz.video import CameraConfig


@dataclass(frozen=True)
class RenderArgs:
    target: Annotated[str, tyro.conf.Positional, tyro.conf.arg(metavar="TARGET")]
    """A clip (built-in name or file), a YAML manifest or folder of clips, a run folder (its
    best.pt, else last.pt) or a .pt checkpoint."""
    out: Annotated[Path, tyro.conf.arg(aliases=("-o",))] = Path("render.mp4")
    """Output video: .mp4 (H.264) or .gif."""
    width: int = 640
    """Frame width in pixels (even, for H.264's 4:2:0 chroma)."""
    height: int = 360
    """Frame height in pixels (even)."""
    fps: float = 30.0
    """Frames per second of the video."""
    seconds: float | None = None
    """Length in seconds (default: the clip's duration; 10 s for a policy)."""
    clip: str | None = None
    """Clip to show when the target holds several: its name or index (default: the first)."""
    worlds: int = 1
    """Policy worlds rolled out side by side in a grid."""
    start: Literal["auto", "zero", "random"] = "auto"
    """Reference start of each policy world: the clip's beginning, random times, or auto
    (beginning for one world, random for several, which would otherwise all be identical)."""
    seed: int = 0
    """Seed of the rollout (random starts, task targets)."""
    ghost: bool = False
    """Draw the time-synchronised reference as a translucent ghost (policies)."""
    ghost_anchor: Literal["character", "reference"] = "character"
    """Where the ghost stands: on the character's ground position, or at the reference's own."""
    ghost_offset: tuple[float, float] = (0.0, 0.0)
    """Ghost's ground-plane (x, y) offset in metres from its anchor; (0, 0) overlays it."""
    text: bool = True
    """Overlay time, the pose error of each frame (policies) and falls."""
    shadows: bool = True
    """Cast shadows (about 3x the frame time on the CPU rasteriser)."""
    camera: CameraConfig = field(default_factory=CameraConfig)
    """Tracking camera."""
    gl: Literal["auto", "egl", "osmesa"] = "auto"
    """Offscreen OpenGL backend (auto: MUJOCO_GL if set, else EGL, else OSMesa)."""
    progress: bool = True
    """Show a progress bar."""


def pick_clip(names: list[str], clip: str | None) -> int:
    if clip is None:
        return 0
    if clip in names:
        return names.index(clip)
    if clip.isdigit() and int(clip) < len(names):
        return int(clip)
    raise ValueError(f"no clip {clip!r}; choose from {', '.join(names)} (or an index)")


def build_playback(args: RenderArgs):
    """The frames to render; loads the policy or the clips named by `args.target`."""
    from motionprior.viz import playback as P

    if P.is_policy(args.target):
        src = P.PolicySource(Path(args.target))
        start = args.start if args.start != "auto" else ("zero" if args.worlds == 1 else "random")
        return src.playback(pick_clip(src.clip_names, args.clip), args.fps,
                            10.0 if args.seconds is None else args.seconds, args.worlds,
                            random_start=start == "random", seed=args.seed)
    clips = P.load_clips(args.target)
    names = list(clips)
    name = names[pick_clip(names, args.clip)]
    if args.worlds != 1:
        print("note: --worlds applies to policies; rendering one clip", file=sys.stderr)
    return P.motion_playback(name, clips[name], args.fps, args.seconds)


def render(args: RenderArgs) -> dict:
    """Render `args` to `args.out`; returns a summary (path, frames, size, timings)."""
    from motionprior.viz.gl import configure_offscreen_gl

    if args.width % 2 or args.height % 2 or args.width < 16 or args.height < 16:
        raise ValueError(f"width and height must be even and >= 16, got {args.width}x"
                         f"{args.height}")
    if args.fps <= 0 or (args.seconds is not None and args.seconds <= 0) or args.worlds < 1:
        raise ValueError("fps and seconds must be positive and worlds at least 1")
    backend = configure_offscreen_gl(None if args.gl == "auto" else args.gl)
    from rich.progress import Progress

    from motionprior.viz.video import frames, write_video

    t0 = time.time()
    pb = build_playback(args)
    t_roll = time.time() - t0
    with Progress(disable=not args.progress) as bar:
        task = bar.add_task("render", total=pb.num_frames)
        n = write_video(args.out, frames(pb, args.width, args.height, args.camera, args.ghost,
                                         args.ghost_anchor, args.ghost_offset, args.text,
                                         args.shadows),
                        args.fps, lambda i: bar.update(task, completed=i))
    out = {"video": str(args.out), "frames": n, "size": f"{args.width}x{args.height}",
           "fps": args.fps, "gl": backend, "source": pb.name,
           "prepare_s": round(t_roll, 2), "render_s": round(time.time() - t0 - t_roll, 2)}
    if pb.pose_error is not None:
        out["mean_pose_error_m"] = round(float(pb.pose_error.mean()), 4)
        out["pose_error_measure"] = ("reference_match against the clip, heading frame, per "
                                     "episode (as motionprior eval)")
        out["falls"] = int(pb.resets[-1].sum())
    return out


def main(argv: list[str]) -> int:
    """Render a clip, or a policy rolled out from its reference (with --ghost: the reference as
    a translucent ghost), to an mp4 or GIF with a camera tracking the root. Offscreen on the
    CPU: EGL or OSMesa on Mesa's llvmpipe (scripts/install_viz_deps.sh installs them)."""
    args = tyro.cli(RenderArgs, args=argv, prog="motionprior render",
                      description=inspect.cleandoc(main.__doc__ or ""))
    try:
        summary = render(args)
    except (ValueError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for k, v in summary.items():
        print(f"  {k:<18} {v}")
    return 0
