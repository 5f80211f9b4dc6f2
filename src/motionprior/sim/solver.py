"""MuJoCo solver settings of the simulated worlds, and the check that a cheaper setting is
equivalent: PD-tracked playback of reference clips under two settings, compared by body
positions and foot contacts."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import mujoco
import mujoco.batch
import numpy as np

from motionprior.characters import humanoid28
from motionprior.motion.library import MotionLibrary
from motionprior.motion.motion import Motion
from motionprior.sim.kinematics import motion_qpos, motion_qvel


@dataclass(frozen=True)
class SolverConfig:
    """The constraint solver's settings (MuJoCo `<option>`); contacts are the feet and bodies
    against the floor only (the character has no self-collision)."""

    iterations: int = 20
    """Newton iterations per step at most (`opt.iterations`)."""
    ls_iterations: int = 10
    """Line-search iterations per Newton iteration at most (`opt.ls_iterations`)."""
    tolerance: float = 1e-8
    """Relative improvement below which the solver stops early (`opt.tolerance`)."""
    cone: Literal["pyramidal", "elliptic"] = "pyramidal"
    """Friction cone model."""
    solver: Literal["newton", "cg", "pgs"] = "newton"
    """Constraint solver (`opt.solver`)."""

    def __post_init__(self) -> None:
        if self.iterations < 1 or self.ls_iterations < 1:
            raise ValueError("solver iterations and ls_iterations must be >= 1")
        if not self.tolerance >= 0:
            raise ValueError(f"solver tolerance must be >= 0, got {self.tolerance}")


_CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
_SOLVERS = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG,
            "pgs": mujoco.mjtSolver.mjSOL_PGS}


def build_model(timestep: float, solver: SolverConfig) -> mujoco.MjModel:
    """The character compiled with these solver settings."""
    model = humanoid28.build_model(timestep)
    model.opt.iterations = solver.iterations
    model.opt.ls_iterations = solver.ls_iterations
    model.opt.tolerance = solver.tolerance
    model.opt.cone = _CONES[solver.cone]
    model.opt.solver = _SOLVERS[solver.solver]
    return model


@dataclass(frozen=True)
class Playback:
    """Body positions (S, N, 15, 3) and foot-floor contacts (S, N, 2) of N PD-tracked
    playbacks, one per start phase, at every control step."""

    body_pos: np.ndarray
    foot_contact: np.ndarray


def _geom(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)


def pd_playback(model: mujoco.MjModel, motion: Motion, starts: int, seconds: float,
                control_hz: float) -> Playback:
    """Start at the clip's state at `starts` evenly spaced phases and track its joint angles
    with the character's PD actuators (no policy), one MjData per start. `motion` carries
    forward kinematics (`with_kinematics`). A chaotic system:
    compare settings over a short horizon, where today's settings do not yet fall."""
    substeps = int(round(1.0 / (control_hz * model.opt.timestep)))
    steps = int(round(seconds * control_hz))
    feet = [_geom(model, f"{b}_geom") for b in humanoid28.FOOT_BODIES]
    floor = _geom(model, "floor")
    dt = 1.0 / control_hz
    pos = np.empty((steps, starts, model.nbody - 1, 3))
    contact = np.zeros((steps, starts, len(feet)), dtype=bool)
    data = mujoco.MjData(model)
    lib = MotionLibrary([motion])
    for k, t0 in enumerate(np.arange(starts) * motion.duration / starts):
        times = t0 + dt * np.arange(steps + 1)
        s = lib.state(np.zeros(len(times), dtype=np.int64), times)
        mujoco.mj_resetData(model, data)
        data.qpos[:] = motion_qpos(s["root_pos"][0], s["root_quat"][0], s["joint_pos"][0])
        data.qvel[:] = motion_qvel(s["root_quat"][:1], s["root_lin_vel"][:1],
                                   s["root_ang_vel"][:1], s["joint_vel"][:1])[0]
        for i in range(steps):
            data.ctrl[:] = s["joint_pos"][i + 1]
            mujoco.mj_step(model, data, nstep=substeps)
            pos[i, k] = data.xpos[1:]
            for c in data.contact[: data.ncon]:
                for j, g in enumerate(feet):
                    if {c.geom1, c.geom2} == {g, floor}:
                        contact[i, k, j] = True
    return Playback(pos, contact)


def compare(base: Playback, other: Playback) -> dict[str, float]:
    """Mean and max body-position difference (m) and the share of (step, start, foot)
    samples whose foot contact differs."""
    d = np.linalg.norm(base.body_pos - other.body_pos, axis=-1)
    return {"mean_body_m": float(d.mean()), "max_body_m": float(d.max()),
            "contact_mismatch": float((base.foot_contact != other.foot_contact).mean())}


def physics_sps(model: mujoco.MjModel, motion: Motion, num_envs: int, steps: int,
                control_hz: float, nthread: int) -> float:
    """Worlds x control steps / s of `mujoco.batch` stepping PD targets of the clip from its
    states at random phases (the env's physics call, nothing around it)."""
    substeps = int(round(1.0 / (control_hz * model.opt.timestep)))
    rng = np.random.default_rng(0)
    t0 = rng.uniform(0, motion.duration, num_envs)
    b = mujoco.batch.Batch(model, nsim=num_envs, nthread=nthread)
    b.reset()
    lib, clip = MotionLibrary([motion]), np.zeros(num_envs, dtype=np.int64)
    s = lib.state(clip, t0)
    b.bind("qpos")[:] = motion_qpos(s["root_pos"], s["root_quat"], s["joint_pos"])
    b.bind("qvel")[:] = motion_qvel(s["root_quat"], s["root_lin_vel"], s["root_ang_vel"],
                                    s["joint_vel"])
    ctrl = b.bind("ctrl")
    targets = [lib.state(clip, t0 + (i + 1) / control_hz)["joint_pos"] for i in range(steps)]
    tic = time.perf_counter()
    for tgt in targets:
        ctrl[:] = tgt
        b.step(nstep=substeps, stage=mujoco.mjtStage.mjSTAGE_POS)
    return num_envs * steps / (time.perf_counter() - tic)
