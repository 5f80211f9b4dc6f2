"""Checkpoints: atomic save, validated load, slim policy export, the policy of a checkpoint.

A checkpoint is a dict saved by `torch.save` and loaded with `weights_only=True`: tensors and
plain containers only, and the config as YAML text (never a pickled object).
"""

from __future__ import annotations

import pickle
from pathlib import Path

import torch

from motionprior.errors import InputFileError
from motionprior.rl.networks import ActorCritic
from motionprior.rl.ppo import build_policy
from motionprior.train.config import ConfigError, TrainConfig, config_from_yaml
from motionprior.train.trainer import weighting_for

VERSIONS = {"motionprior-checkpoint": 2, "motionprior-policy": 1}
"""Each checkpoint format's newest version this code reads (older ones hold the same keys)."""
FORMATS = tuple(VERSIONS)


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
        with path.open("rb") as f:
            head = f.read(2)
    except OSError as e:
        raise CheckpointError(path, f"cannot read file ({e.__class__.__name__})") from None
    # torch.save writes a zip archive (legacy: a pickle, protocol >= 2); anything else is not
    # a checkpoint, and is said so rather than reported as a refused pickle opcode.
    if head != b"PK" and head[:1] != b"\x80":
        raise CheckpointError(path, "not a torch checkpoint ("
                              + ("empty file)" if not head else "neither a zip nor a pickle)"))
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        lines = [x for x in str(e).splitlines() if "unsupported" in x.lower() or "error:" in x]
        why = lines[-1].split("error:")[-1].strip()[:120] if lines else "unsafe content"
        raise CheckpointError(path, f"refused by weights_only loading ({why})") from None
    except Exception as e:  # truncated zip, garbage bytes, an .npz renamed: all the file's fault
        raise CheckpointError(path, f"not a readable checkpoint (truncated or not a torch "
                                    f"file: {e.__class__.__name__})") from None
    if not isinstance(state, dict):
        raise CheckpointError(path, f"not a motionprior checkpoint (holds a "
                                    f"{type(state).__name__}, not a dict)")
    fmt = state.get("format")
    if not isinstance(fmt, str) or fmt not in FORMATS:  # a tensor would compare per element
        raise CheckpointError(path, "not a motionprior checkpoint (no 'format' key of ours)")
    version = state.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise CheckpointError(path, f"checkpoint has no valid 'version' (got {version!r:.40})")
    if version > VERSIONS[fmt]:
        raise CheckpointError(path, f"{fmt} version {version} is newer than this motionprior "
                                    f"reads (up to {VERSIONS[fmt]}); upgrade motionprior")
    if not isinstance(state.get("config"), str) or not isinstance(state.get("trainer"), dict):
        raise CheckpointError(path, "checkpoint lacks its 'config' text or 'trainer' state")
    t = state["trainer"]
    if not isinstance(t.get("ppo"), dict) or not isinstance(t["ppo"].get("policy"), dict):
        raise CheckpointError(path, "checkpoint lacks the policy's weights")
    for key in ("samples", "iteration"):
        value = t.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise CheckpointError(path, f"checkpoint's trainer.{key} is not a non-negative "
                                        f"integer (got {value!r:.40})")
    return state


def resolve_checkpoint(target: Path) -> Path:
    """A checkpoint file, or a run folder's best.pt, else last.pt, else policy.pt."""
    if target.is_dir():
        names = ("best.pt", "last.pt", "policy.pt")
        return next((target / n for n in names if (target / n).exists()), target / "last.pt")
    return target


def checkpoint_config(state: dict, path: Path) -> TrainConfig:
    """The config recorded in a loaded checkpoint."""
    try:
        return config_from_yaml(state["config"], path)
    except ConfigError as e:  # "PATH: its config: problem", so the path is the file's own
        raise CheckpointError(path, f"its config: {e.problem}") from None


def load_policy(target: Path) -> tuple[TrainConfig, dict, Path]:
    """(TrainConfig, checkpoint dict, checkpoint path) of a checkpoint or run folder."""
    path = resolve_checkpoint(Path(target))
    state = load_checkpoint(path)
    return checkpoint_config(state, path), state, path


def deployed_weights(state: dict) -> dict:
    """The policy weights a checkpoint deploys: the moving average of the weights when its
    run kept one (`TrainConfig.policy_ema`), else the trained weights (a slim policy holds
    only these, as its `ppo.policy`)."""
    t = state["trainer"]
    return t["ema"]["policy"] if isinstance(t.get("ema"), dict) else t["ppo"]["policy"]


def policy_shapes(state: dict, path: Path | str = "<checkpoint>") -> tuple[int, int]:
    """(observation width, action count) of a checkpoint's policy, read from its weights (the
    normaliser's mean and the log-std), so no env or training data is needed to rebuild it."""
    weights = deployed_weights(state)
    sizes = []
    for key in ("obs_norm.mean", "log_std"):
        t = weights.get(key)
        if not isinstance(t, torch.Tensor) or t.ndim != 1 or t.numel() == 0:
            raise CheckpointError(path, f"policy weights lack a 1-D {key} (the policy's shape)")
        sizes.append(int(t.numel()))
    return sizes[0], sizes[1]


def policy_from_checkpoint(cfg: TrainConfig, state: dict, num_obs: int | None = None,
                           num_actions: int | None = None,
                           path: Path | str = "<checkpoint>") -> ActorCritic:
    """The trained actor-critic (with its observation normaliser) of a checkpoint, built by
    PPO's own constructor, for an env of `num_obs` / `num_actions` (default: the shapes its
    weights hold). The weights are checked against it first (names, shapes, dtypes, finite
    values), so a mismatch names the tensor instead of surfacing as a torch error."""
    if num_obs is None or num_actions is None:
        shape = policy_shapes(state, path)
        num_obs = shape[0] if num_obs is None else num_obs
        num_actions = shape[1] if num_actions is None else num_actions
    policy = build_policy(cfg.ppo, num_obs, num_actions, len(weighting_for(cfg).channel_weights))
    weights = deployed_weights(state)
    _check_weights(path, weights, policy.state_dict())
    try:
        policy.load_state_dict(weights)
    except Exception as e:  # backstop: _check_weights should leave nothing for torch to refuse
        first = str(e).strip().splitlines()[0] if str(e).strip() else e.__class__.__name__
        raise CheckpointError(path, f"policy weights do not fit the configured network "
                                    f"({first[:160]})") from None
    return policy.eval()


def _check_weights(path: Path | str, weights: dict, expected: dict[str, torch.Tensor]) -> None:
    fit = "policy weights do not fit the configured network"
    bad = [k for k in weights if not isinstance(k, str)]
    if bad:
        raise CheckpointError(path, f"{fit}: key {bad[0]!r:.40} is not a tensor name")
    missing = [k for k in expected if k not in weights]
    extra = [k for k in weights if k not in expected]
    if missing or extra:
        parts = ([f"missing {', '.join(missing[:3])}"] if missing else []) + (
            [f"unexpected {', '.join(extra[:3])}"] if extra else [])
        raise CheckpointError(path, f"{fit} ({'; '.join(parts)})")
    for key, want in expected.items():
        got = weights[key]
        if not isinstance(got, torch.Tensor):
            raise CheckpointError(path, f"{fit}: {key} is a {type(got).__name__}, not a tensor")
        if got.shape != want.shape:
            raise CheckpointError(path, f"{fit}: {key} has shape {tuple(got.shape)}, expected "
                                        f"{tuple(want.shape)}")
        if got.is_floating_point() != want.is_floating_point() or got.is_complex():
            raise CheckpointError(path, f"{fit}: {key} has dtype {got.dtype}, expected "
                                        f"{want.dtype}")
        if got.is_floating_point() and not bool(torch.isfinite(got).all()):
            raise CheckpointError(path, f"policy weights contain NaN or inf (in {key})")
        if key.endswith("obs_norm.var") and bool((got < 0).any()):
            raise CheckpointError(path, f"policy weights: {key} has a negative variance")


def slim_policy(state: dict) -> dict:
    """A checkpoint dict cut down to a small deployable one: config, provenance and policy
    only (no optimiser, replay, env)."""
    t = state["trainer"]
    return {"format": "motionprior-policy", "version": 1, "config": state["config"],
            "elapsed": state.get("elapsed"), "best": state.get("best"),
            "provenance": state.get("provenance"),
            "trainer": {"ppo": {"policy": deployed_weights(state)}, "samples": t["samples"],
                        "iteration": t["iteration"]}}


def export_policy(checkpoint: Path, out: Path) -> None:
    """`slim_policy` of a checkpoint file, saved to `out`."""
    save_checkpoint(out, slim_policy(load_checkpoint(checkpoint)))
