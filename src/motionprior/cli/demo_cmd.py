"""`motionprior demo`: the built-in walk on the character, its playback error and the floors."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

from motionprior.characters import humanoid28
from motionprior.motion.io import load_motion
from motionprior.motion.pose_error import pose_error
from motionprior.sim.backend import CpuBackend
from motionprior.sim.kinematics import motion_qpos, motion_qvel, with_kinematics


@dataclass(frozen=True)
class DemoArgs:
    motion: str = "walk"
    """Clip to play (built-in name or file)."""
    shared_data: Path = Path(__file__).resolve().parents[3] / ".." / "shared" / "data"
    """Folder of the poselib reference clips whose conversion floors are printed."""
    train_minutes: float = 3.0
    """Length of the brief training run (0: skip)."""
    checkpoint: Path = Path(__file__).parents[1] / "data" / "policies" / "walk.pt"
    """Shipped checkpoint (run folder or .pt file) evaluated at the end: by default the
    walking policy in the package's data (checkpoints/walk/policy.pt in the repository)."""
    episodes: int = 8
    """Evaluation episodes of the shipped checkpoint (20 s cap)."""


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
    if files:
        from motionprior.eval.floor import conversion_floor

        print("conversion floor (poselib FK vs ours, pose error):")
        for f in files:
            fl = conversion_floor(f)
            print(f"  {f.parent.name}/{f.name:<24} mean {fl['mean_m']:.2e} m  "
                  f"max {fl['max_m']:.2e} m")
    else:
        print(f"conversion floors: no poselib clips under {args.shared_data}")
    if args.train_minutes > 0:
        from motionprior.cli.train_cmd import train_main

        print(f"\nbrief training: preset walk for {args.train_minutes:g} min")
        shutil.rmtree(Path("runs") / "demo", ignore_errors=True)  # a fresh run each time
        train_main(["--preset", "walk", "--max-minutes", str(args.train_minutes),
                    "--max-samples", str(int(args.train_minutes * 60 * 6000)),
                    "--out", str(Path("runs") / "demo"), "--eval-every", "0"])
    if not args.checkpoint.exists():
        print(f"no shipped checkpoint at {args.checkpoint}")
        return 0
    from motionprior.train.evaluation import evaluate_checkpoint

    print(f"\nshipped checkpoint {args.checkpoint}: {args.episodes} episodes, 20 s cap")
    Path("runs").mkdir(exist_ok=True)
    result, _ = evaluate_checkpoint(args.checkpoint, args.episodes, 20.0, (),
                                    Path("runs") / "demo_checkpoint_eval.json")
    for key in ("samples", "wall_clock_s", "dtw_pose_error_m", "pose_error_m",
                "episode_length_s", "fall_rate"):
        v = result[key]
        print(f"  {key:<22} {v:.4f}" if isinstance(v, float) else f"  {key:<22} {v}")
    return 0
