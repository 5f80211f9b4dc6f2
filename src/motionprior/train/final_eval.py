"""A finished run's final performance, as `compare` measures it: its final policy under the
task's own commands and under the walking command (evaluation seed 1234), the same policy on a
second evaluation seed, and every kept final checkpoint (`TrainConfig.final_checkpoints`)
under the walking command. The noise budget (`eval.noise`) is made of these three files."""

from __future__ import annotations

import json
from pathlib import Path

from motionprior import jsonio
from motionprior.eval.policy_eval import walking_view
from motionprior.train.evaluation import EVAL_SEED, evaluate_checkpoint
from motionprior.train.run import FINAL, final_policies

EVAL = "eval.json"
"""The final policy's evaluation (seed EVAL_SEED), turning and walking."""
SEED2_EVAL = "eval_seed2.json"
"""The final policy under the walking command on SEED2: the evaluation seed's share of noise."""
TAIL_EVAL = "eval_tail.json"
"""The kept final checkpoints under the walking command: the checkpoint's share of noise."""
SEED2 = 4321


def _numbers(result: dict) -> dict:
    return {k: v for k, v in walking_view(result).items() if isinstance(v, (int, float))}


def evaluate_run(run: Path, policy: Path, episodes: int, seconds: float,
                 references: tuple[str, ...], motion_override: str | None = None) -> dict:
    """Write EVAL, SEED2_EVAL and (when the run kept final checkpoints) TAIL_EVAL into `run`
    for its final policy `policy` (last.pt, or its slim copy); returns EVAL's result."""
    result, _ = evaluate_checkpoint(policy, episodes, seconds, references, run / EVAL,
                                    motion_override)
    evaluate_checkpoint(policy, episodes, seconds, references, run / SEED2_EVAL,
                        motion_override, seed=SEED2, turning=False)
    kept = final_policies(run)
    if kept:
        tail = []
        for path in kept[:-1]:  # the last one is the final policy, evaluated above
            ev, _ = evaluate_checkpoint(path, episodes, seconds, references,
                                        run / FINAL / f"{path.stem}_eval.json",
                                        motion_override, turning=False)
            tail.append({"samples": ev["samples"], **_numbers(ev)})
        tail.append({"samples": result["samples"], **_numbers(result)})
        jsonio.write(run / TAIL_EVAL, {"eval_seed": EVAL_SEED, "checkpoints": tail})
    return result


def read_run(run: Path) -> dict:
    """A finished run's evaluations as one entry: EVAL's keys, its walking numbers under
    "walking/KEY", and "seed2" / "tail" (walking numbers) where those files exist."""
    result = json.loads((run / EVAL).read_text())
    entry = {**result, **{f"walking/{k}": v for k, v in _numbers(result).items()}}
    if (run / SEED2_EVAL).exists():
        entry["seed2"] = _numbers(json.loads((run / SEED2_EVAL).read_text()))
    if (run / TAIL_EVAL).exists():
        entry["tail"] = json.loads((run / TAIL_EVAL).read_text())["checkpoints"]
    return entry
