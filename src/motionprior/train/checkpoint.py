"""Checkpoints: atomic save, validated load, slim policy export, the policy of a checkpoint.

A checkpoint is a dict saved by `torch.save` and loaded with `weights_only=True`: tensors and
plain containers only, and the config as YAML text (never a pickled object).
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path

import torch

from motionprior.errors import InputFileError
from motionprior.rl.networks import ActorCritic
from motionprior.rl.ppo import build_policy
from motionprior.train.config import TrainConfig, config_from_yaml

FORMATS = ("motionprior-checkpoint", "motionprior-policy")


class CheckpointError(InputFileError):
    """A checkpoint file is unreadable, unsafe, or not one of ours."""


def save_checkpoint(path: Path, payload: dict) -> None:
    """Atomic: write a temp file beside the target, then rename over it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)


def load_checkpoint(path: Path) -> dict:
    """A checkpoint of ours, checked at the boundary: readable, refused by nothing in
    `weights_only`, a dict of our format with a config and a trainer state."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(path, "checkpoint not found")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        lines = [x for x in str(e).splitlines() if "Unsupported" in x or "error:" in x]
        why = lines[-1].split("error:")[-1].strip()[:120] if lines else "unsafe content"
        raise CheckpointError(path, f"refused by weights_only loading ({why})") from None
    except (RuntimeError, EOFError, zipfile.BadZipFile, ValueError, OSError) as e:
        raise CheckpointError(path, f"not a readable checkpoint (truncated or not a torch "
                                    f"file: {e.__class__.__name__})") from None
    if not isinstance(state, dict) or state.get("format") not in FORMATS:
        raise CheckpointError(path, "not a motionprior checkpoint (no 'format' key of ours)")
    if not isinstance(state.get("config"), str) or not isinstance(state.get("trainer"), dict):
        raise CheckpointError(path, "checkpoint lacks its 'config' text or 'trainer' state")
    t = state["trainer"]
    if not isinstance(t.get("ppo"), dict) or not isinstance(t["ppo"].get("policy"), dict):
        raise CheckpointError(path, "checkpoint lacks the policy's weights")
    for key in ("samples", "iteration"):
        if isinstance(t.get(key), bool) or not isinstance(t.get(key), int):
            raise CheckpointError(path, f"checkpoint's trainer.{key} is not an integer")
    return state


def resolve_checkpoint(target: Path) -> Path:
    """A checkpoint file, or a run folder's best.pt, else last.pt, else policy.pt."""
    if target.is_dir():
        names = ("best.pt", "last.pt", "policy.pt")
        return next((target / n for n in names if (target / n).exists()), target / "last.pt")
    return target


def load_policy(target: Path) -> tuple[TrainConfig, dict, Path]:
    """(TrainConfig, checkpoint dict, checkpoint path) of a checkpoint or run folder."""
    path = resolve_checkpoint(Path(target))
    state = load_checkpoint(path)
    return config_from_yaml(state["config"], f"{path} (its config)"), state, path


def policy_from_checkpoint(cfg: TrainConfig, state: dict, num_obs: int, num_actions: int,
                           path: Path | str = "<checkpoint>") -> ActorCritic:
    """The trained actor-critic (with its observation normaliser) of a checkpoint, built by
    PPO's own constructor."""
    policy = build_policy(cfg.ppo, num_obs, num_actions)
    weights = state["trainer"]["ppo"]["policy"]
    try:
        policy.load_state_dict(weights)
    except (RuntimeError, KeyError, TypeError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else e.__class__.__name__
        raise CheckpointError(path, f"policy weights do not fit the configured network "
                                    f"({first[:160]})") from None
    if not all(torch.isfinite(v).all() for v in weights.values() if v.is_floating_point()):
        raise CheckpointError(path, "policy weights contain NaN or inf")
    return policy.eval()


def export_policy(checkpoint: Path, out: Path) -> None:
    """A small deployable checkpoint: config, provenance and policy only (no optimiser,
    replay, env)."""
    state = load_checkpoint(checkpoint)
    t = state["trainer"]
    save_checkpoint(out, {"format": "motionprior-policy", "version": 1,
                          "config": state["config"], "elapsed": state.get("elapsed"),
                          "best": state.get("best"), "provenance": state.get("provenance"),
                          "trainer": {"ppo": {"policy": t["ppo"]["policy"]},
                                      "samples": t["samples"], "iteration": t["iteration"]}})
