"""`motionprior bench env` and `motionprior bench train`: throughput against the physics floor.

Each bench measures, in the same run and configuration, the real thing and the physics alone,
and prints both rates and their ratio: what the Python side (actions, PD targets, observations,
features, resets; for training also inference, PPO and discriminator updates) costs on top of
the simulator. Both do the same physics: the PD targets the real run sent are recorded and
replayed, from the same starting state, through the same `mujoco.batch` call with no Python
work around it.
"""

from __future__ import annotations

import inspect
import json
import os
import statistics
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import torch
import tyro

from motionprior import jsonio
from motionprior.cli.bench_bound import bound_line, update_bound
from motionprior.cli.bench_physics import PhysicsBench, bench_physics
from motionprior.env.imitation import EnvConfig, ImitationEnv, sim_threads, usable_cores
from motionprior.env.tasks import TaskConfig
from motionprior.train.provenance import cpu_model


@dataclass(frozen=True)
class EnvBench:
    """Physics-only vs full `ImitationEnv.step` samples/s for several numbers of worlds."""

    sizes: tuple[int, ...] = (256, 512, 1024)
    """Numbers of parallel worlds to measure."""
    steps: int = 30
    """Policy steps per timed segment (30 = one second of simulated time at 30 Hz)."""
    rounds: int = 3
    """Alternating physics-only / env segments per size; the median of each is reported
    (alternating keeps both measurements under the same background load)."""
    nthread: int = 0
    """Simulation threads (0: all usable cores)."""
    backend: Literal["cpu", "warp"] = "cpu"
    """Simulator backend ('warp': MuJoCo Warp on its default device; the gpu extra)."""
    torch_threads: int = 1
    """Torch intra-op threads for the env's small tensor ops (0: torch's default; with more
    than 1 torch's thread pool contends with the simulator's threads for the cores)."""
    motion: str = "walk"
    """Clip the env resets from (built-in name, file or YAML manifest)."""
    task: Literal["none", "heading"] = "none"
    """Task whose observation and reward the env computes."""
    tracking: bool = False
    """Also compute the tracking reward against the reference each step."""
    target: float = 0.8
    """Ratio env / physics-only that counts as met."""


@dataclass(frozen=True)
class TrainBench:
    """End-to-end training samples/s vs physics-only samples/s of the same configuration."""

    preset: str = "walk"
    """Training preset whose configuration is measured (`motionprior train --preset`)."""
    num_envs: int = 0
    """Parallel worlds (0: the preset's)."""
    num_steps: int = 0
    """Rollout steps per world per iteration (0: the preset's)."""
    iterations: int = 6
    """Timed iterations, after two untimed warm-up iterations. Each is followed by a replay of
    its own physics, so both rates see the same background load; medians are reported."""
    nthread: int = 0
    """Simulation threads (0: all usable cores)."""
    torch_threads: int = 0
    """Torch intra-op threads (0: torch's default)."""
    profile: bool = False
    """Also print each stage's time per iteration and share, with one periodic evaluation
    timed and spread over the preset's `eval_every` iterations."""
    target: float = 0.7
    """Ratio training / physics-only that counts as met."""
    device: str = "cpu"
    """Torch device of the learner ('cuda' on a GPU machine)."""
    backend: Literal["cpu", "warp"] = "cpu"
    """Physics backend: 'cpu' (mujoco.batch) or 'warp' (MuJoCo Warp, the gpu extra)."""
    nproc: tuple[int, ...] = ()
    """Rank counts to compare, each run by torchrun in a child process (every rank gets
    usable cores / ranks simulation threads, one torch thread and num_envs / ranks worlds:
    the same batch per iteration at every rank count); prints a table of samples/s over all
    ranks. Empty: measure this process (under torchrun: all its ranks)."""
    hidden: tuple[int, ...] = ()
    """Actor and critic hidden widths (empty: the preset's), to measure what a smaller
    network would buy before a learning curve says whether it learns as well."""
    num_epochs: int = 0
    """PPO epochs per iteration (0: the preset's)."""
    json_out: Path | None = None
    """Also write the measured rates to this JSON file."""


def _header(nthread: int) -> str:
    cores = usable_cores()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{cpu_model()}: simulation threads {sim_threads(nthread)} of {cores} usable cores, "
            f"torch threads {torch.get_num_threads()}; load average {load:.2f} (other processes "
            "on these cores lower both columns)")


class RecordedTargets:
    """Wraps a backend's `step` during a timed run: keeps every PD-target array it was sent
    and the time spent inside it."""

    def __init__(self, backend) -> None:
        self.backend, self.targets, self.inside = backend, [], 0.0
        self.rows = backend.get_rows()  # where the run starts

    def __enter__(self) -> RecordedTargets:
        inner = self.backend.step

        def step(targets):
            self.targets.append(targets.copy())
            t = time.perf_counter()
            inner(targets)
            self.inside += time.perf_counter() - t

        self.backend.step = step
        return self

    def __exit__(self, *exc) -> None:
        del self.backend.step  # the class's method again

    def replay_sps(self) -> float:
        """Worlds x steps / s of the bare batch step over the recorded targets, from the
        recorded starting state."""
        b = self.backend
        b.set_rows(self.rows)
        tic = time.perf_counter()
        for targets in self.targets:
            b.physics_only_step(targets)
        return b.num_envs * len(self.targets) / (time.perf_counter() - tic)


def _env_round(env: ImitationEnv, steps: int, generator: torch.Generator
               ) -> tuple[float, float, float]:
    """(env samples/s, physics-only samples/s of the same targets, physics share of the env
    step) for one segment of uniform random actions (drawn before timing)."""
    env.reset()
    actions = [2 * torch.rand(env.num_envs, env.num_actions, generator=generator) - 1
               for _ in range(steps)]
    with RecordedTargets(env.backend) as rec:
        tic = time.perf_counter()
        for a in actions:
            env.step(a)
        wall = time.perf_counter() - tic
    return env.num_envs * steps / wall, rec.replay_sps(), rec.inside / wall


def _verdict(ratio: float, target: float) -> str:
    return "ok" if ratio >= target else "below"


def bench_env(args: EnvBench) -> int:
    from motionprior.train.data import build_library

    library = build_library(args.motion)
    print(_header(args.nthread) if args.backend == "cpu" else
          f"backend warp (MuJoCo Warp, float32) on its default device; load average "
          f"{os.getloadavg()[0]:.2f}")
    print(f"env step = actions, PD targets, physics, observations, features, resets; "
          f"{args.rounds} x {args.steps} steps per size, medians; target ratio {args.target}")
    print("physics-only replays the env's own PD targets from the same start state")
    print(f"{'N':>6} {'physics-only/s':>15} {'env/s':>10} {'ratio':>6} {'target':>6} "
          f"{'physics share of env step':>26}")
    g = torch.Generator().manual_seed(0)
    for n in args.sizes:
        cfg = EnvConfig(num_envs=n, nthread=args.nthread, tracking=args.tracking,
                        task=TaskConfig(name=args.task), backend=args.backend)
        try:
            env = ImitationEnv(cfg, library, seed=0)
        except ValueError as e:  # the warp extra missing
            print(f"motionprior bench: {e}", file=sys.stderr)
            return 2
        env.reset()
        env.step(torch.zeros(n, env.num_actions))  # first-call costs stay out of the timing
        phys, full, share = [], [], []
        for _ in range(args.rounds):
            sps, physics, inside = _env_round(env, args.steps, g)
            full.append(sps)
            phys.append(physics)
            share.append(inside)
        p, f = statistics.median(phys), statistics.median(full)
        print(f"{n:>6} {p:>15,.0f} {f:>10,.0f} {f / p:>6.2f} {_verdict(f / p, args.target):>6} "
              f"{statistics.median(share):>26.0%}")
    return 0


def _bench_config(args: TrainBench):
    from motionprior.train.presets import preset_config

    cfg = preset_config(args.preset)
    env = replace(cfg.env, num_envs=args.num_envs or cfg.env.num_envs, nthread=args.nthread,
                  backend=args.backend)
    ppo = replace(cfg.ppo, num_epochs=args.num_epochs or cfg.ppo.num_epochs,
                  actor_hidden=args.hidden or cfg.ppo.actor_hidden,
                  critic_hidden=args.hidden or cfg.ppo.critic_hidden)
    return replace(cfg, num_steps=args.num_steps or cfg.num_steps,
                   torch_threads=args.torch_threads, device=args.device, env=env, ppo=ppo)


def bench_train(args: TrainBench) -> int:
    from motionprior.nn import distributed
    from motionprior.train.data import run_library
    from motionprior.train.evaluation import evaluate_trainer
    from motionprior.train.trainer import Trainer

    if args.nproc:
        return _bench_ranks(args)
    distributed.init_from_env("cpu")
    world, lead = distributed.world_size(), distributed.rank() == 0
    try:
        cfg = _bench_config(args)
    except ValueError as e:
        print(f"motionprior bench: {e}", file=sys.stderr)
        return 2
    trainer = Trainer(cfg, run_library(cfg))
    if lead:
        print(_header(trainer.env.cfg.nthread))
    for _ in range(2):  # warm-up: allocations, first discriminator batches, replay filling
        trainer.iterate()
    start = dict(trainer.timing)
    n = cfg.num_steps * trainer.env.num_envs
    train_sps, phys_sps = [], []
    for _ in range(args.iterations):
        with RecordedTargets(trainer.env.backend) as rec:
            tic = time.perf_counter()
            trainer.iterate()
            wall = time.perf_counter() - tic
        # all ranks together: their samples over the ranks' mean time (the collectives in
        # every update keep them within one iteration of each other); their replays run side
        # by side (the all-reduce before them lines them up)
        wall = float(distributed.all_sum(torch.tensor(wall)).item()) / world
        distributed.all_sum(torch.zeros(1))
        rows = rec.backend.get_rows()
        phys_sps.append(float(distributed.all_sum(torch.tensor(rec.replay_sps())).item()))
        rec.backend.set_rows(rows)  # training goes on from where it was
        train_sps.append(world * n / wall)
    spent = {k: (trainer.timing[k] - start[k]) / args.iterations for k in trainer.timing}
    ratios = [t / p for t, p in zip(train_sps, phys_sps, strict=True)]
    ratio = statistics.median(ratios)
    eval_s, bound = 0.0, {}
    if args.profile and lead and cfg.eval_every:
        tic = time.perf_counter()
        evaluate_trainer(trainer)
        eval_s = time.perf_counter() - tic
    if not lead:
        return 0
    print(f"preset {args.preset}: N={trainer.env.num_envs} x {cfg.num_steps} steps, networks "
          f"{cfg.ppo.actor_hidden} x {cfg.ppo.num_epochs} epochs, "
          f"{args.iterations} timed iterations (medians), reward={cfg.reward}, "
          f"variant={cfg.variant}, task={cfg.env.task.name}")
    print(f"  ranks                  {world:>10}  ({sim_threads(trainer.env.cfg.nthread)} "
          "simulation thread(s) each; samples/s below are of all ranks)")
    print(f"  training (end to end)  {statistics.median(train_sps):>10,.0f} samples/s")
    print(f"  physics only           {statistics.median(phys_sps):>10,.0f} samples/s")
    print(f"  ratio                  {ratio:>10.2f}  (per iteration {min(ratios):.2f}-"
          f"{max(ratios):.2f}; target {args.target}: {_verdict(ratio, args.target)})")
    total = sum(spent.values())
    print("  time shares: " + ", ".join(f"{k} {v / total:.0%}" for k, v in spent.items()))
    if args.profile:
        print(_profile_table(spent, eval_s, cfg.eval_every))
        bound = update_bound(trainer, spent, ratio)
        print(bound_line(bound))
    if trainer.inputs:
        print(_feature_saving(trainer, spent["windows"]))
    if args.json_out:
        args.json_out.write_text(jsonio.dumps({
            "cpu": cpu_model(), "ranks": world, "nthread": trainer.env.cfg.nthread,
            "preset": args.preset, "hidden": list(cfg.ppo.actor_hidden),
            "num_epochs": cfg.ppo.num_epochs,
            "training_sps": statistics.median(train_sps),
            "physics_sps": statistics.median(phys_sps), "ratio": ratio,
            "stages_s": spent, "evaluation_s": eval_s, "eval_every": cfg.eval_every,
            **bound}))
    return 0


def _profile_table(spent: dict[str, float], eval_s: float, eval_every: int) -> str:
    """Per stage: ms per iteration and share of an iteration, the periodic evaluation spread
    over the iterations between evaluations."""
    rows = dict(spent)
    if eval_every and eval_s:
        rows["evaluation"] = eval_s / eval_every
    total = sum(rows.values())
    from motionprior.train.trainer import STAGES

    names = {**STAGES, "evaluation": f"periodic evaluation (1 per {eval_every} it.)"}
    lines = [f"  {'stage':<40} {'ms/iteration':>12} {'share':>6}"]
    lines += [f"  {names[k]:<40} {1000 * v:>12.1f} {v / total:>6.1%}" for k, v in rows.items()]
    lines.append(f"  {'total':<40} {1000 * total:>12.1f} {1:>6.0%}")
    return "\n".join(lines)


def _feature_saving(trainer, per_iteration_s: float) -> str:
    """What featurising each state once saves against storing and featurising every step's
    whole state window (the trainer's way before): memory of the rollout's kept states (the
    bases of reset episodes aside) and featurisation time, both measured here."""
    t, n = trainer.cfg.num_steps, trainer.env.num_envs
    hist = trainer.env.history
    windows = hist[None].expand(t, -1, -1, -1).reshape(t * n, *hist.shape[1:]).clone()
    tic = time.perf_counter()
    for s in trainer.inputs:
        s(windows)
    every = time.perf_counter() - tic
    mb = trainer._states.numel() * trainer._states.element_size() / 2**20
    window_mb = windows.numel() * windows.element_size() / 2**20
    return (f"  rollout states kept   {mb:.1f} MB per iteration (whole state windows: "
            f"{window_mb:.1f} MB); featurising {1000 * per_iteration_s:.0f} ms per iteration "
            f"(every window's states featurised: {1000 * every:.0f} ms)")


def _bench_ranks(args: TrainBench) -> int:
    """`bench train` under torchrun at each rank count; one table."""
    import subprocess
    import tempfile
    from dataclasses import fields

    cores = usable_cores()
    cfg = _bench_config(args)
    total = cfg.env.num_envs
    rows = []
    for n in args.nproc:
        if n < 1 or cores % n:
            print(f"motionprior bench: --nproc {n}: use a divisor of the {cores} usable cores",
                  file=sys.stderr)
            return 2
        if total % n:
            print(f"motionprior bench: --nproc {n}: {total} worlds do not split evenly",
                  file=sys.stderr)
            return 2
        flags = ["--num-envs", str(total // n)]  # the same batch per iteration, split
        for f in fields(args):
            value = getattr(args, f.name)
            if f.name in ("nproc", "nthread", "torch_threads", "json_out", "profile",
                          "num_envs") or value == ():  # an empty tuple: the preset's
                continue
            flag = f"--{f.name.replace('_', '-')}"
            flags += [flag, *map(str, value)] if isinstance(value, tuple) else [flag, str(value)]
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "rates.json"
            cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone",
                   "--nproc-per-node", str(n), "-m", "motionprior", "bench", "train",
                   "--nthread", str(cores // n), "--torch-threads", "1", "--json-out",
                   str(out), *flags]
            p = subprocess.run(cmd, capture_output=True, text=True,
                               env={**os.environ, "OMP_NUM_THREADS": "1"})
            if p.returncode != 0 or not out.exists():
                print(f"motionprior bench: {n} rank(s) failed: {p.stderr.strip()[-500:]}",
                      file=sys.stderr)
                return 2
            r = json.loads(out.read_text())
        rows.append((n, cores // n, r["training_sps"], r["physics_sps"]))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{cores} usable cores, one torch thread per rank; load average {load:.2f} (other "
          "processes on these cores lower every column)")
    print(f"N={total} worlds split over the ranks x {cfg.num_steps} steps x "
          f"{args.iterations} iterations, preset {args.preset}; gloo")
    print(f"{'ranks':>6} {'threads/rank':>13} {'training/s':>11} {'physics-only/s':>15} "
          f"{'ratio':>6} {'vs 1 rank':>10}")
    for ranks, threads, train, phys in rows:
        print(f"{ranks:>6} {threads:>13} {train:>11,.0f} {phys:>15,.0f} {train / phys:>6.2f} "
              f"{train / rows[0][2]:>10.2f}")
    return 0


def main(argv: list[str]) -> int:
    """Benchmarks: `env` (env.step vs bare physics), `train` (training vs bare physics) and
    `physics` (solver settings: speed against accuracy)."""
    args = tyro.extras.subcommand_cli_from_dict(
        {"env": EnvBench, "train": TrainBench, "physics": PhysicsBench},
        prog="motionprior bench", args=argv,
        description=inspect.cleandoc(main.__doc__ or ""))
    threads = torch.get_num_threads()  # the benches set it; callers in-process keep theirs
    try:
        if isinstance(args, EnvBench):
            if args.torch_threads:
                torch.set_num_threads(args.torch_threads)
            return bench_env(args)
        if isinstance(args, TrainBench):
            return bench_train(args)  # the Trainer applies --torch-threads
        if isinstance(args, PhysicsBench):
            return bench_physics(args)
    finally:
        torch.set_num_threads(threads)
    print(f"motionprior bench: unknown benchmark {args!r}", file=sys.stderr)
    return 2
