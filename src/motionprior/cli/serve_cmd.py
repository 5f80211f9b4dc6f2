"""`motionprior serve`: the browser viewer of a clip, a dataset of clips or a policy rollout."""

from __future__ import annotations

import inspect
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Annotated, Literal

import tyro


@dataclass(frozen=True)
class ServeArgs:
    target: Annotated[str, tyro.conf.Positional, tyro.conf.arg(metavar="TARGET")]
    """A clip (built-in name or file), a YAML manifest or folder of clips (a dropdown picks
    the clip), a run folder (its best.pt, else last.pt) or a .pt checkpoint."""
    host: str = "127.0.0.1"
    """Address to listen on. Loopback by default: the viewer has no authentication."""
    port: int = 8080
    """Port to listen on (the next free one is used when it is taken)."""
    fps: float = 30.0
    """Rate of the precomputed frames and of playback at speed 1."""
    seconds: float | None = None
    """Length of each clip (default: its duration) or policy rollout (default: 10 s)."""
    seed: int = 0
    """Seed of policy rollouts (task targets)."""
    play: bool = True
    """Start playing (otherwise paused at frame 0)."""
    follow: bool = True
    """Keep the character centred (the floor moves under it)."""
    ghost_anchor: Literal["character", "reference"] = "character"
    """Where a policy's reference ghost stands: on the character's ground position, or at the
    reference's own."""
    ghost_offset: tuple[float, float] = (0.0, 0.0)
    """Ghost's ground-plane (x, y) offset in metres from its anchor; (0, 0) overlays it."""
    screenshot: Path | None = None
    """Instead of serving until Ctrl-C: open the viewer in headless Chromium, save a PNG
    screenshot here and exit."""
    screenshot_frame: int = 0
    """Frame shown in the screenshot (playback is paused for it)."""
    window: tuple[int, int] = (1280, 720)
    """Browser window (width, height) of the screenshot."""


def playback_sources(args: ServeArgs) -> dict[str, Callable]:
    """Clip name -> function computing its frames (run when the clip is first shown)."""
    from motionprior.viz import playback as P

    if P.is_policy(args.target):
        src = P.PolicySource(Path(args.target))
        seconds = 10.0 if args.seconds is None else args.seconds
        out = {}
        for i, name in enumerate(src.clip_names):
            key = name if name not in out else f"{name}-{i}"
            out[key] = partial(src.playback, i, args.fps, seconds, 1, False, args.seed)
        return out
    return {name: partial(P.motion_playback, name, m, args.fps, args.seconds)
            for name, m in P.load_clips(args.target).items()}


def take_screenshot(viewer, path: Path, frame: int, window: tuple[int, int]) -> None:
    from PIL import Image

    from motionprior.viz.browser import Chromium

    viewer.playing.value = False
    viewer.frame.value = frame
    with Chromium(*window) as browser:
        browser.navigate(viewer.capture_url)
        img = browser.settled_screenshot()
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(img).save(path, optimize=True)


def main(argv: list[str]) -> int:
    """Serve a browser viewer (viser) of a clip, a dataset of clips or a policy rollout with
    its reference ghost: play/pause, a frame slider, clip selection. Open the printed URL."""
    args = tyro.cli(ServeArgs, args=argv, prog="motionprior serve",
                      description=inspect.cleandoc(main.__doc__ or ""))
    from motionprior.viz.viewer import Viewer

    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(f"warning: listening on {args.host}: anyone who can reach it can use the viewer",
              file=sys.stderr)
    viewer = Viewer(playback_sources(args), args.host, args.port,
                    play=args.play and args.screenshot is None, follow=args.follow,
                    ghost_anchor=args.ghost_anchor, ghost_offset=args.ghost_offset)
    try:
        if args.screenshot is not None:
            take_screenshot(viewer, args.screenshot, args.screenshot_frame, args.window)
            print(f"screenshot: {args.screenshot}")
            return 0
        print(f"viewer: http://{args.host}:{viewer.port}/  (Ctrl-C to stop)")
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        return 0
    except (RuntimeError, TimeoutError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    finally:
        viewer.close()
