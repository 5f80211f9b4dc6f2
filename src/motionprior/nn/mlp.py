"""MLPs and their activations, shared by the actor-critic and the discriminators."""

from __future__ import annotations

from typing import Literal

from torch import nn

Activation = Literal["elu", "relu", "tanh", "silu"]


def activation_layer(name: Activation) -> nn.Module:
    if name == "elu":
        return nn.ELU()
    if name == "relu":
        return nn.ReLU()
    if name == "tanh":
        return nn.Tanh()
    if name == "silu":
        return nn.SiLU()
    raise ValueError(f"unknown activation {name!r}")


def mlp(
    in_dim: int, hidden: tuple[int, ...], out_dim: int, activation: Activation = "elu"
) -> nn.Sequential:
    """Linear layers of sizes ``in_dim -> *hidden -> out_dim``, activation between them."""
    layers: list[nn.Module] = []
    dims = (in_dim, *hidden)
    for a, b in zip(dims[:-1], dims[1:], strict=True):
        layers += [nn.Linear(a, b), activation_layer(activation)]
    layers.append(nn.Linear(dims[-1], out_dim))
    return nn.Sequential(*layers)
