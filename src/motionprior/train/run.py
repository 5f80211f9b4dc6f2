"""Running a training job: run folder, logs, progress bar, periodic evaluation, checkpoints,
provenance, exact resume."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

from motionprior import jsonio
from motionprior.nn import distributed
from motionprior.train.checkpoint import (
    checkpoint_config,
    export_policy,
    load_checkpoint,
    save_checkpoint,
    slim_policy,
)
from motionprior.train.config import (
    ConfigError,
    TrainConfig,
    apply_overrides,
    config_diff,
    config_to_yaml,
    read_config,
)
from motionprior.train.data import capture_warnings, run_library
from motionprior.train.evaluation import evaluate_trainer
from motionprior.train.provenance import close_segment, new_segment, write_provenance
from motionprior.train.trainer import Trainer


def _progress(enabled: bool):
    from rich.progress import (
        BarColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(TextColumn("[bold]train"), BarColumn(), TextColumn("{task.completed:,.0f}/"
                    "{task.total:,.0f} samples"), TextColumn("{task.fields[info]}"),
                    TimeElapsedColumn(), TimeRemainingColumn(), disable=not enabled)


def selection_score(ev: dict) -> float:
    """Falls first, then DTW error: a policy that falls at once has a short, deceptively low
    pose error. DTW in the heading frame, so that heading-task runs are not scored by the
    directions they were told to face."""
    return 10.0 * ev["fall_rate"] + ev["dtw_local_pose_error_m"]


def _cut_metrics(path: Path, iteration: int) -> None:
    """Drop logged iterations past the checkpoint a resume starts from (they are redone)."""
    if not path.exists():
        return
    keep = [line for line in path.read_text().splitlines()
            if line.strip() and json.loads(line)["iteration"] <= iteration]
    tmp = path.with_suffix(".tmp")
    tmp.write_text("".join(line + "\n" for line in keep))
    tmp.replace(path)


def run_training(cfg: TrainConfig, out: Path, progress: bool = True) -> int:
    """Train a new run into `out`."""
    return _train(cfg, out, progress)


def resume_training(run: Path, overrides: tuple[str, ...] = (), progress: bool = True) -> int:
    """Continue `run` from its last checkpoint with the configuration recorded there
    (config.yaml must agree with it), changed only by explicit `FIELD=VALUE` overrides; those
    are recorded in the new provenance segment with the iteration where they took effect."""
    state = load_checkpoint(run / "last.pt")
    recorded = checkpoint_config(state, run / "last.pt")
    edited = config_diff(recorded, read_config(run / "config.yaml"))
    if edited:
        raise ConfigError(run / "config.yaml", f"differs from the checkpoint's config in "
                          f"{', '.join(sorted(edited))}; resume continues the recorded "
                          "configuration: restore the file and use --override FIELD=VALUE")
    cfg, changed = apply_overrides(recorded, overrides)
    return _train(cfg, run, progress, state, changed)


def _train(cfg: TrainConfig, out: Path, progress: bool, state: dict | None = None,
           overrides: dict | None = None) -> int:
    """The run loop; `state` (a loaded last.pt) resumes from it. Under torchrun every rank
    runs it: rank 0 (the lead) alone evaluates and writes; each checkpoint holds every rank's
    trainer state (worlds, generators, replay buffers), so a resume continues each rank."""
    from torch.utils.tensorboard import SummaryWriter

    distributed.init_from_env(cfg.device)
    lead, world = distributed.rank() == 0, distributed.world_size()
    resume = state is not None
    if resume and int(state.get("world_size", 1)) != world:
        raise ConfigError(out / "last.pt", f"was written by {state.get('world_size', 1)} "
                          f"rank(s); resume it with the same number (this start has {world})")
    library = run_library(cfg)
    if lead and not resume:
        for line in capture_warnings(cfg.motion, library):
            print(f"warning: {line} (see `motionprior motion info`; `--ground clip` grounds "
                  "a clip, `motion convert` fixes more)", file=sys.stderr)
    try:  # a config the trainer refuses (e.g. adaptive weighting without a task) is bad input
        trainer = Trainer(cfg, library)
    except ValueError as e:
        raise ConfigError(out / "config.yaml" if resume else "the config", str(e)) from None
    if lead:
        out.mkdir(parents=True, exist_ok=True)
    if resume:
        rank = distributed.rank()
        trainer.load_state_dict(state["trainer"] if rank == 0 else state["ranks"][rank - 1])
        best = {"score": float(state.get("best", math.inf))}
        elapsed0 = float(state.get("elapsed", 0.0))
        segments = list((state.get("provenance") or {}).get("segments", []))
        best_file = out / "best.pt"
        if lead:
            _cut_metrics(out / "metrics.jsonl", trainer.iteration)
            if best_file.exists() and load_checkpoint(best_file)["trainer"]["iteration"] > \
                    trainer.iteration:
                best_file.unlink()  # from the discarded stretch after the checkpoint: redone
            for kept in final_policies(out):  # likewise
                if load_checkpoint(kept)["trainer"]["samples"] > trainer.samples:
                    kept.unlink()
    else:
        best, elapsed0, segments = {"score": math.inf}, 0.0, []
    segment = new_segment(trainer.iteration, trainer.samples, overrides)
    start = time.time()

    def provenance() -> dict:
        return {"segments": [*segments, close_segment(segment, trainer.iteration,
                                                      trainer.samples, time.time() - start)]}

    def save(path: Path, every_rank: bool = True) -> None:
        """Called by every rank together (the gather), or by the lead alone with
        every_rank=False (best.pt: a policy to keep, resumed from only on one rank)."""
        states = distributed.gather_to_rank0(trainer.state_dict()) if every_rank else None
        if not lead:
            return
        prov = provenance()
        extra = {"world_size": world, "ranks": states[1:]} if world > 1 and states else {}
        save_checkpoint(path, {"format": "motionprior-checkpoint", "version": 2,
                               "config": config_to_yaml(cfg), "trainer": trainer.state_dict(),
                               "best": best["score"], "elapsed": elapsed0 + time.time() - start,
                               "provenance": prov, **extra})
        write_provenance(out / "provenance.json", prov["segments"])

    def save_final() -> None:
        """A slim policy into FINAL (lead only), named by its sample count."""
        policy = {"ppo": {"policy": trainer.deployed_policy.state_dict()},
                  "samples": trainer.samples, "iteration": trainer.iteration}
        save_checkpoint(out / FINAL / f"samples-{trainer.samples:012d}.pt", slim_policy(
            {"config": config_to_yaml(cfg), "trainer": policy, "best": best["score"],
             "elapsed": elapsed0 + time.time() - start, "provenance": provenance()}))

    if lead:
        (out / "config.yaml").write_text(config_to_yaml(cfg))
        write_provenance(out / "provenance.json", provenance()["segments"])
    _loop(cfg, trainer, out, progress and lead, save, lambda: elapsed0 + time.time() - start,
          best, SummaryWriter(str(out / "tb")) if lead else None, save_final)
    save(out / "last.pt")
    if lead and cfg.final_checkpoints:
        save_final()  # the last of them: the policy of last.pt
    if lead:
        # the slim deployable policy: the best checkpoint when evaluations chose one
        export_policy(out / "best.pt" if (out / "best.pt").exists() else out / "last.pt",
                      out / "policy.pt")
        print(f"run folder: {out}  samples: {trainer.samples:,}  "
              f"iterations: {trainer.iteration}" + (f"  ranks: {world}" if world > 1 else ""))
    return 0


FINAL = "final"
"""The run folder's subfolder of final slim policies (`TrainConfig.final_checkpoints`)."""


def final_policies(run: Path) -> list[Path]:
    """The run's kept final policies, in training order."""
    return sorted((run / FINAL).glob("samples-*.pt"))


def final_marks(cfg: TrainConfig) -> list[int]:
    """Sample counts after which a final policy is kept, the budget's end excluded (that one
    is written after the loop): `final_checkpoints` evenly over the last `final_span`."""
    k = cfg.final_checkpoints
    if k < 2 or cfg.sample_budget is None:
        return []
    return [int(cfg.max_samples * (1 - cfg.final_span * (k - 1 - i) / (k - 1)))
            for i in range(k - 1)]


def _loop(cfg: TrainConfig, trainer: Trainer, out: Path, progress: bool, save, elapsed,
          best: dict[str, float], writer, save_final) -> None:
    """Iterate until the budget is spent; `best["score"]` follows the best selection score.
    `writer` None: a rank that neither evaluates nor writes; stops are agreed by all ranks,
    so they leave the loop at the same iteration."""
    lead = writer is not None
    marks = [m for m in final_marks(cfg) if m > trainer.samples]
    log = (out / "metrics.jsonl").open("a") if lead else None
    with _progress(progress) as bar:
        task = bar.add_task("train", total=cfg.max_samples, completed=trainer.samples, info="")
        while trainer.samples < cfg.max_samples:
            if distributed.agree(lead and bool(cfg.max_minutes)
                                 and elapsed() > 60 * cfg.max_minutes):
                break
            m = trainer.iterate()
            m["wall_s"] = elapsed()
            it = trainer.iteration
            reached = False
            if lead:
                if cfg.eval_every and it % cfg.eval_every == 0:
                    ev = evaluate_trainer(trainer)
                    m.update({f"eval/{k}": v for k, v in ev.items() if isinstance(v, float)})
                    if trainer.ema is not None:  # the trained weights too, to compare with
                        m.update({f"eval_trained/{k}": v for k, v in
                                  evaluate_trainer(trainer, trained=True).items()
                                  if isinstance(v, float)})
                    score = selection_score(ev)
                    if score < best["score"]:
                        best["score"] = score
                        save(out / "best.pt", every_rank=False)
                log.write(jsonio.dumps(m) + "\n")
                log.flush()
                for k, v in m.items():
                    if isinstance(v, (int, float)) and math.isfinite(v):
                        writer.add_scalar(k, v, trainer.samples)
                reached = bool(cfg.stop_at_dtw and "eval/fall_rate" in m
                               and m["eval/fall_rate"] == 0
                               and m["eval/dtw_local_pose_error_m"] <= cfg.stop_at_dtw)
            reached = distributed.agree(reached)
            if marks and trainer.samples >= marks[0] and trainer.samples < cfg.max_samples:
                while marks and trainer.samples >= marks[0]:
                    marks.pop(0)
                if lead:
                    save_final()
            if it % cfg.checkpoint_every == 0 and not reached:
                save(out / "last.pt")
            bar.update(task, completed=trainer.samples, info=(
                f"{m['sps/total']:,.0f} sps  ep {m['episode_length']:.0f}  "
                f"r_S {m['reward/style']:.2f}"))
            if reached:
                if lead:
                    print(f"stop: DTW {m['eval/dtw_local_pose_error_m']:.4f} m <= "
                          f"{cfg.stop_at_dtw} m with no falls at {trainer.samples:,} samples")
                break
    if lead:
        log.close()
        writer.close()
