"""`motionprior view MOTION`: play a clip on the character in MuJoCo's interactive viewer."""

from __future__ import annotations

import inspect
import os
import sys
import time
from dataclasses import dataclass

import tyro

NO_DISPLAY = ("no display: DISPLAY and WAYLAND_DISPLAY are unset, so the interactive viewer "
              "cannot open; use `motionprior render` for a video")


@dataclass(frozen=True)
class ViewArgs:
    motion: tyro.conf.Positional[str]
    """Clip to play: a built-in name (see `motionprior motion list`) or a clip file."""
    speed: float = 1.0
    """Playback speed (1: the clip's own frame rate)."""
    track: bool = True
    """Camera follows the pelvis."""


def has_display() -> bool:
    """On Linux a window needs an X11 or Wayland server; macOS and Windows always have one."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def play(motion_name: str, speed: float, track: bool) -> int:
    """Loop the clip's frames at its fps (times speed) until the viewer window is closed."""
    import mujoco
    import mujoco.viewer

    from motionprior.characters import humanoid28
    from motionprior.motion.io import load_motion
    from motionprior.sim.kinematics import motion_qpos

    motion = load_motion(motion_name)
    model = humanoid28.build_model()
    data = mujoco.MjData(model)
    qpos = motion_qpos(motion.root_pos, motion.root_quat, motion.joint_pos)
    # on macOS launch_passive needs the `mjpython` launcher instead of python
    with mujoco.viewer.launch_passive(model, data) as viewer:
        if track:
            viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            viewer.cam.trackbodyid = 1  # pelvis
        start = time.perf_counter()
        frame_dt = 1.0 / (motion.fps * speed)
        k = 0
        while viewer.is_running():
            data.qpos[:] = qpos[k % motion.num_frames]
            mujoco.mj_forward(model, data)
            viewer.sync()
            # follow the wall clock: slow redraws skip frames rather than slow the clip down
            k = max(k + 1, int((time.perf_counter() - start) / frame_dt))
            time.sleep(max(0.0, start + k * frame_dt - time.perf_counter()))
    return 0


def main(argv: list[str]) -> int:
    """Play a clip on the humanoid in MuJoCo's interactive viewer, looping, at the clip's
    frame rate. Needs a display; without one, exits with status 2 (see `motionprior render`
    for a video instead)."""
    args = tyro.cli(ViewArgs, args=argv, prog="motionprior view",
                    description=inspect.cleandoc(main.__doc__ or ""))
    if args.speed <= 0:
        print(f"error: --speed must be positive, got {args.speed}", file=sys.stderr)
        return 2
    if not has_display():
        print(NO_DISPLAY, file=sys.stderr)
        return 2
    return play(args.motion, args.speed, args.track)
