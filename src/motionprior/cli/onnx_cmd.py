"""`motionprior export RUN -o policy.onnx`: the policy as ONNX, for inference without torch."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro


@dataclass(frozen=True)
class OnnxArgs:
    """Export a trained policy's actor (observation normaliser folded in, deterministic
    action) as ONNX: input `obs` (batch, num_obs) float32, output `action` (batch, 28)."""

    target: Annotated[tyro.conf.Positional[Path], tyro.conf.arg(metavar="RUN|CHECKPOINT")]
    """A run folder (its best.pt, else last.pt) or a .pt checkpoint."""
    out: Annotated[Path, tyro.conf.arg(aliases=("-o",))] = Path("policy.onnx")
    """Output .onnx file (its folder must exist)."""
    opset: int = 17
    """ONNX opset version."""


def main(argv: list[str]) -> int:
    try:
        args = tyro.cli(OnnxArgs, args=argv, prog="motionprior export")
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    from motionprior.train.onnx_export import export_onnx

    info = export_onnx(args.target, args.out, args.opset)
    print(f"wrote {info['onnx']}: {info['checkpoint']} actor, obs {info['obs']} -> actions "
          f"{info['actions']}, opset {info['opset']}")
    return 0
