"""`motionprior demo`: the built-in walk on the character, its playback error and the floors."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

from motionprior.characters import humanoid28
from motionprior.eval.pose_error import pose_error
from motionprior.motion.io import load_motion
from motionprior.sim.backend import CpuBackend
from motionprior.sim.kinematics import motion_qpos, motion_qvel, with_kinematics


@dataclass(frozen=True)
class DemoArgs:
    motion: str = "walk"
    """Clip to play (built-in name or file)."""
    shared_data: Path = Path(__file__).resolve().parents[3] / ".." / "shared" / "data"
    """Folder of the poselib reference clips whose conversion floors are printed."""


def playback_error(motion_name: str) -> tuple[dict, float]:
    """Play every frame of the clip on the simulated character (state set in the simulator,
    bodies read back) and compare with the clip's own body positions."""
    motion = with_kinematics(load_motion(motion_name))
    model = humanoid28.build_model()
    backend = CpuBackend(model, motion.num_frames, substeps=1)
    qpos = motion_qpos(motion.root_pos, motion.root_quat, motion.joint_pos)
    qvel = motion_qvel(motion.root_quat, motion.root_lin_vel, motion.root_ang_vel,
                       motion.joint_vel)
    backend.set_state(np.arange(motion.num_frames), qpos, qvel)
    played = backend.state().xpos.copy()
    return motion.summary(), pose_error(played, motion.body_pos)


def main(argv: list[str]) -> int:
    """Load the built-in DeepMimic walk, print its summary, play it kinematically on the
    character and print the playback pose error and the poselib conversion floors."""
    args = tyro.cli(DemoArgs, args=argv, prog="motionprior demo", description=main.__doc__)
    summary, err = playback_error(args.motion)
    print("clip summary")
    for k, v in summary.items():
        print(f"  {k:<22} {v}")
    print(f"kinematic playback pose error vs clip: {err:.3e} m")
    files = sorted(args.shared_data.glob("*/amp_humanoid_walk.npy"))
    if not files:
        print(f"conversion floors: no poselib clips under {args.shared_data}")
        return 0
    from motionprior.eval.floor import conversion_floor

    print("conversion floor (poselib FK vs ours, pose error):")
    for f in files:
        fl = conversion_floor(f)
        print(f"  {f.parent.name}/{f.name:<24} mean {fl['mean_m']:.2e} m  max {fl['max_m']:.2e} m")
    return 0
