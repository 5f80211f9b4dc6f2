"""The trained actor as ONNX: observation normaliser folded in, deterministic action out."""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import torch
from torch import nn

from motionprior.errors import InputFileError
from motionprior.rl.networks import ActorCritic
from motionprior.train.checkpoint import load_policy, policy_from_checkpoint, policy_shapes


class DeterministicActor(nn.Module):
    """obs (B, num_obs) -> action (B, num_actions): clip((obs - mean) / std) through the
    actor MLP, exactly `ActorCritic.act_inference`."""

    def __init__(self, policy: ActorCritic):
        super().__init__()
        self.obs_norm, self.actor = policy.obs_norm, policy.actor

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.actor(self.obs_norm(obs))


def load_actor(target: Path) -> tuple[DeterministicActor, int, Path]:
    """The checkpoint's actor and its observation width."""
    cfg, state, ckpt = load_policy(target)
    # the shapes from the weights: no env, so no training data (a run's dataset may be gone)
    policy = policy_from_checkpoint(cfg, state, path=ckpt)
    return DeterministicActor(policy).eval(), policy_shapes(state, ckpt)[0], ckpt


def export_onnx(target: Path, out: Path, opset: int = 17) -> dict[str, object]:
    """Write the actor of `target` (a run folder or .pt) to `out` (written atomically)."""
    try:
        import onnx
        import onnxscript  # noqa: F401  (torch's ONNX exporter needs it)
    except ImportError:
        raise InputFileError(out, "ONNX export needs the onnx extra: pip install "
                             "'motionprior[onnx]'") from None
    if out.suffix.lower() != ".onnx":
        raise InputFileError(out, "output must be a .onnx file")
    if not out.parent.is_dir():
        raise InputFileError(out, "output folder does not exist")
    actor, num_obs, ckpt = load_actor(target)
    tmp = out.with_name(f".{out.name}.tmp")
    try:
        with torch.no_grad(), contextlib.redirect_stdout(io.StringIO()):
            # torch.export-based exporter (the TorchScript one is deprecated); batch dynamic
            torch.onnx.export(actor, (torch.zeros(2, num_obs),), str(tmp), opset_version=opset,
                              input_names=["obs"], output_names=["action"],
                              dynamic_shapes=({0: torch.export.Dim("batch")},), dynamo=True,
                              verbose=False)
        onnx.checker.check_model(onnx.load(str(tmp)))
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return {"onnx": str(out), "checkpoint": str(ckpt), "obs": num_obs,
            "actions": int(actor.actor[-1].out_features), "opset": opset}
