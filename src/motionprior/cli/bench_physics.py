"""`motionprior bench physics`: solver settings, for speed against accuracy.

Each candidate setting is measured against today's (`SolverConfig()`) in one run: physics-only
samples/s of `mujoco.batch` (rounds alternate between the candidates, medians), and the
difference of PD-tracked playbacks of clips (no policy: the PD actuators track the clip's joint
angles from its states at evenly spaced phases, for a short horizon) in mean body position and
in foot contacts. A setting is equivalent when every clip stays within `max_mean_mm` and no
foot contact differs.
"""

from __future__ import annotations

import statistics
from dataclasses import asdict, dataclass
from pathlib import Path

from motionprior import jsonio
from motionprior.sim.solver import SolverConfig, build_model, compare, pd_playback, physics_sps

CANDIDATES: tuple[tuple[str, SolverConfig], ...] = (
    ("today: newton, 20 it., 10 ls it., tol 1e-8", SolverConfig()),
    ("newton, 10 it., 5 ls it., tol 1e-6", SolverConfig(iterations=10, ls_iterations=5,
                                                        tolerance=1e-6)),
    ("newton, 4 it., 4 ls it.", SolverConfig(iterations=4, ls_iterations=4)),
    ("newton, 2 it., 4 ls it., tol 1e-6", SolverConfig(iterations=2, ls_iterations=4,
                                                       tolerance=1e-6)),
    ("newton, elliptic cone", SolverConfig(cone="elliptic")),
    ("pgs", SolverConfig(solver="pgs")),
    ("cg", SolverConfig(solver="cg")),
)


@dataclass(frozen=True)
class PhysicsBench:
    """Physics-only samples/s and PD-playback accuracy of solver settings against today's."""

    clips: tuple[str, ...] = ("walk", "run")
    """Clips played back (built-in names, files or manifests' first clips)."""
    starts: int = 32
    """Playback start phases per clip, evenly spaced."""
    seconds: float = 1.0
    """Playback horizon (s): short, since untracked playback falls and diverges after."""
    num_envs: int = 256
    """Worlds of the speed measurement (the training default)."""
    steps: int = 30
    """Control steps per timed round."""
    rounds: int = 5
    """Timed rounds per candidate, alternating between candidates."""
    nthread: int = 0
    """Simulation threads (0: all usable cores)."""
    physics_hz: float = 120.0
    """Physics rate (the env's default)."""
    policy_hz: float = 30.0
    """Control rate (the env's default)."""
    max_mean_mm: float = 1.0
    """Largest mean body-position difference (mm) that counts as equivalent."""
    json_out: Path | None = None
    """Also write every setting's rate and differences to this JSON file."""


def bench_physics(args: PhysicsBench) -> int:
    from motionprior.env.imitation import sim_threads
    from motionprior.train.data import build_library

    motions = {c: build_library(c).motions[0] for c in args.clips}
    nthread = sim_threads(args.nthread)
    models = [build_model(1.0 / args.physics_hz, cfg) for _, cfg in CANDIDATES]
    base = {c: pd_playback(models[0], m, args.starts, args.seconds, args.policy_hz)
            for c, m in motions.items()}
    speed: list[list[float]] = [[] for _ in CANDIDATES]
    first = next(iter(motions.values()))
    for _ in range(args.rounds):
        for i, model in enumerate(models):
            speed[i].append(physics_sps(model, first, args.num_envs, args.steps,
                                        args.policy_hz, nthread))
    today = statistics.median(speed[0])
    print(f"physics-only: {args.num_envs} worlds, {nthread} thread(s), {args.rounds} x "
          f"{args.steps} steps per setting (alternating, medians); PD playback: "
          f"{args.starts} starts x {args.seconds:g} s per clip, against today's setting")
    clip_cols = "".join(f" {c + ' mean mm':>14} {c + ' contacts':>14}" for c in motions)
    print(f"{'setting':<44} {'samples/s':>10} {'vs today':>8}{clip_cols}  equivalent")
    rows = []
    for (name, cfg), model, sps in zip(CANDIDATES, models, speed, strict=True):
        cols, same, diffs = "", True, {}
        for c, m in motions.items():
            d = diffs[c] = compare(base[c], pd_playback(model, m, args.starts, args.seconds,
                                                        args.policy_hz))
            same &= d["mean_body_m"] * 1000 <= args.max_mean_mm and d["contact_mismatch"] == 0
            cols += f" {1000 * d['mean_body_m']:>14.3f} {d['contact_mismatch']:>14.2%}"
        med = statistics.median(sps)
        print(f"{name:<44} {med:>10,.0f} {med / today:>8.2f}{cols}  {'yes' if same else 'no'}")
        rows.append({"setting": name, "solver": asdict(cfg), "physics_sps": med,
                     "vs_today": med / today, "playback": diffs, "equivalent": same})
    if args.json_out:
        jsonio.write(args.json_out, {"num_envs": args.num_envs, "nthread": nthread,
                                     "settings": rows})
    return 0
