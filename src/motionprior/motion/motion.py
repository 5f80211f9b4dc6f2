"""A motion clip on the humanoid28 character: frames of root pose and 28 hinge angles.

Pure data: no simulator import. Body positions/rotations (forward kinematics) are attached by
`motionprior.sim.kinematics.with_kinematics`, which runs MuJoCo over all frames at once.

Conventions: frame i is at time i / fps, the clip lasts (T - 1) / fps. A looping clip's last
frame closes the cycle (it is the first pose again, displaced by `cycle_offset` on the ground),
so time wraps with period `duration` and each wrap adds `cycle_offset` to the root position.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from motionprior.characters.humanoid28 import NUM_DOF
from motionprior.motion import quat as Q


@dataclass(frozen=True)
class Motion:
    name: str
    source: str
    fps: float
    loop: bool
    root_pos: np.ndarray  # (T, 3) world, metres
    root_quat: np.ndarray  # (T, 4) w-x-y-z, world from pelvis
    joint_pos: np.ndarray  # (T, 28) hinge angles, radians
    fixes: tuple[str, ...] = ()  # defect fixes applied by `motion convert`, in order
    body_pos: np.ndarray | None = field(default=None, repr=False)  # (T, 15, 3) from FK
    body_quat: np.ndarray | None = field(default=None, repr=False)  # (T, 15, 4) from FK

    def __post_init__(self) -> None:
        t = self.root_pos.shape[0]
        if self.root_pos.shape != (t, 3) or self.root_quat.shape != (t, 4):
            raise ValueError(f"{self.name}: root arrays must be (T,3) and (T,4)")
        if self.joint_pos.shape != (t, NUM_DOF):
            raise ValueError(f"{self.name}: joint_pos must be (T,{NUM_DOF}), got "
                             f"{self.joint_pos.shape}")
        if t < 2:
            raise ValueError(f"{self.name}: a clip needs at least 2 frames, got {t}")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"{self.name}: fps must be positive, got {self.fps}")
        # ValueError here is a programming error: loaders validate files first
        # (motion.validate) and raise MotionFileError naming the file instead.
        for arr in (self.root_pos, self.root_quat, self.joint_pos):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{self.name}: NaN or inf in the frames")
        if not np.all(np.linalg.norm(self.root_quat, axis=1) >= Q.MIN_NORM):
            raise ValueError(f"{self.name}: zero-norm or denormal root quaternion")

    @property
    def num_frames(self) -> int:
        return self.root_pos.shape[0]

    @property
    def dt(self) -> float:
        return 1.0 / self.fps

    @property
    def duration(self) -> float:
        return (self.num_frames - 1) / self.fps

    @property
    def cycle_offset(self) -> np.ndarray:
        """Ground-plane root displacement per loop cycle (zero for non-looping clips)."""
        if not self.loop:
            return np.zeros(3)
        d = self.root_pos[-1] - self.root_pos[0]
        return np.array([d[0], d[1], 0.0])

    def _diff(self, x: np.ndarray) -> np.ndarray:
        """Forward differences; the last frame repeats frame 0's rate (loop) or the previous."""
        v = np.empty_like(x)
        v[:-1] = (x[1:] - x[:-1]) * self.fps
        v[-1] = v[0] if self.loop else v[-2]
        return v

    @cached_property
    def root_lin_vel(self) -> np.ndarray:
        """(T, 3) world-frame root linear velocity."""
        return self._diff(self.root_pos)

    @cached_property
    def root_ang_vel(self) -> np.ndarray:
        """(T, 3) world-frame root angular velocity."""
        w = np.empty((self.num_frames, 3))
        w[:-1] = Q.angular_velocity(self.root_quat[:-1], self.root_quat[1:], self.dt)
        w[-1] = w[0] if self.loop else w[-2]
        return w

    @cached_property
    def joint_vel(self) -> np.ndarray:
        """(T, 28) hinge angular rates."""
        return self._diff(self.joint_pos)

    def with_frames(self, **changes) -> Motion:
        """A copy with some arrays replaced; derived kinematics are dropped."""
        changes.setdefault("body_pos", None)
        changes.setdefault("body_quat", None)
        return replace(self, **changes)

    @property
    def mean_root_speed(self) -> float:
        """Ground path length of the root over the clip's duration (m/s)."""
        disp = np.linalg.norm(np.diff(self.root_pos[:, :2], axis=0), axis=1).sum()
        return float(disp / max(self.duration, 1e-9))

    def summary(self) -> dict[str, object]:
        return {
            "name": self.name,
            "source": self.source,
            "frames": self.num_frames,
            "fps": round(self.fps, 4),
            "duration_s": round(self.duration, 4),
            "loop": self.loop,
            "mean_root_speed_mps": round(self.mean_root_speed, 4),
            "root_height_m": [round(float(self.root_pos[:, 2].min()), 4),
                              round(float(self.root_pos[:, 2].max()), 4)],
            "fixes": list(self.fixes),
        }


def wrap_times(times: np.ndarray, duration, fps, frames, loop
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frame0, blend, cycles) of times in seconds in clips of the given duration, fps, frame
    count and looping (scalars, or arrays per time): looping clips wrap, others clamp."""
    times = np.asarray(times, dtype=np.float64)
    cycles = np.where(loop, np.floor(times / duration), 0.0)
    local = np.where(loop, times - cycles * duration, np.clip(times, 0.0, duration))
    pos = local * fps
    f0 = np.clip(np.floor(pos).astype(np.int64), 0, np.asarray(frames) - 2)
    return f0, pos - f0, cycles


def frame_index(motion: Motion, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                             np.ndarray]:
    """(frame0, frame1, blend, cycles) for times in seconds; wraps looping clips."""
    f0, a, cycles = wrap_times(times, motion.duration, motion.fps, motion.num_frames,
                               motion.loop)
    return f0, f0 + 1, a, cycles


def frame_arrays(motion: Motion) -> dict[str, np.ndarray]:
    """Per-frame arrays that interpolation blends. Body positions are not among them: between
    frames they come from FK of the blended pose (`sim.kinematics.pose_bodies`), never from
    blending the frames' positions."""
    return {
        "root_pos": motion.root_pos,
        "root_quat": motion.root_quat,
        "joint_pos": motion.joint_pos,
        "root_lin_vel": motion.root_lin_vel,
        "root_ang_vel": motion.root_ang_vel,
        "joint_vel": motion.joint_vel,
    }


def blend_frames(arrays: dict[str, np.ndarray], f0: np.ndarray, f1: np.ndarray, a: np.ndarray,
                 offset: np.ndarray) -> dict[str, np.ndarray]:
    """Blend frames f0 -> f1 by a; root rotation by slerp; `offset` (N, 3) moves positions."""
    out = {}
    for key, x in arrays.items():
        if key == "root_quat":
            out[key] = Q.quat_slerp(x[f0], x[f1], a)
            continue
        w = a.reshape(a.shape + (1,) * (x.ndim - 1))
        out[key] = (1.0 - w) * x[f0] + w * x[f1]
    out["root_pos"] = out["root_pos"] + offset
    return out


def interpolate(motion: Motion, times: np.ndarray) -> dict[str, np.ndarray]:
    """State of the clip at arbitrary times: root pos/quat (slerp), joints, velocities."""
    f0, f1, a, cycles = frame_index(motion, times)
    return blend_frames(frame_arrays(motion), f0, f1, a, cycles[:, None] * motion.cycle_offset)


def resample(motion: Motion, fps: float, duration: float | None = None) -> Motion:
    """The motion sampled at `fps` over [0, duration] (default: its own; no looping past its
    end, so the result is a non-looping clip)."""
    duration = motion.duration if duration is None else duration
    n = int(np.floor(duration * fps + 1e-9)) + 1
    # as a non-looping clip: a looping one would wrap its end time onto frame 0's pose
    s = interpolate(motion.with_frames(loop=False), np.arange(n) / fps)
    return Motion(name=motion.name, source=motion.source, fps=fps, loop=False,
                  root_pos=s["root_pos"], root_quat=s["root_quat"], joint_pos=s["joint_pos"])
