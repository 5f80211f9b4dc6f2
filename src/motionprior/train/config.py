"""Training configuration: the dataclasses, their strict YAML form, presets and overrides.

Strict: a key the dataclass does not know, or a value of the wrong type, is an `InputFileError`
naming the file and the key (with the closest known key), never a silent default.
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from motionprior.amp.discriminator import DiscriminatorConfig
from motionprior.amp.weighting import WeightingConfig
from motionprior.env.imitation import EnvConfig
from motionprior.errors import InputFileError, closest
from motionprior.rl.ppo import PPOConfig

CONFIG_SCHEMA = 2
"""The newest config schema this code reads (raise it, with a migration, when keys change)."""

SCHEMA_1_VALUES: dict[str, Any] = {"policy_ema": 0.0, "anneal_span": 0.0,
                                   "anneal_disc": False, "style_termination": 0.0}
"""Schema 2's new keys at the values that reproduce a schema-1 run (its config lacks them);
a schema-2 config that lacks one gets the current default."""


UNBOUNDED_SAMPLES = 10**12
"""`max_samples` of a run bounded by wall-clock instead (`compare --budget 30m`): its end in
samples is unknown, so nothing is scheduled by the sample budget."""


class ConfigError(InputFileError):
    """A config file (or an override) has an unknown key or a value of the wrong type."""


@dataclass
class TrainConfig:
    motion: str = "walk"
    """Training clip: a built-in name (see `motionprior motion list`), a clip file, a built
    dataset (.npz), or a dataset manifest (.yaml: clips with weights; its train split)."""
    ground: Literal["none", "clip", "frame"] = "none"
    """A single clip file (your capture): put its lowest foot point on the floor, once for the
    clip ('clip', flight phases stay) or in every frame ('frame'), as `motion convert --ground`
    does. A manifest grounds per clip itself."""
    reward: Literal["amp", "tracking", "add"] = "amp"
    """Style source: 'amp' (adversarial motion prior), 'tracking' (DeepMimic-style reward
    against the time-synchronised reference: the Tracking baseline) or 'add' (the same
    reference, its differences from the character scored by an adversarial differential
    discriminator, `amp.differential`; `disc` configures it)."""
    variant: Literal["amp", "hierarchical"] = "amp"
    """Discriminators: 'amp' (one, on s_t, s_t+1) or 'hierarchical' (local + global window)."""
    global_window: int = 10
    """Hierarchical: states in the global discriminator's window (10 at 30 Hz ~ 0.33 s)."""
    beta: float = 0.5
    """Hierarchical: r_S = beta r_local + (1 - beta) r_global."""
    num_steps: int = 16
    """Rollout steps per world per iteration."""
    max_samples: int = 2_000_000
    """Stop after this many environment samples."""
    max_minutes: float = 0.0
    """Stop after this many wall-clock minutes (0: no limit)."""
    eval_every: int = 25
    """Iterations between pose-error evaluations (0: never); at 25 and 4,096 samples per
    iteration the last 10 span 1M samples, and they cost about 0.5 % of a run."""
    eval_episodes: int = 8
    """Episodes of each periodic evaluation."""
    eval_seconds: float = 10.0
    """Episode cap of each periodic evaluation (s)."""
    eval_seed: int = 100
    """Seed of the periodic evaluations' start times (they choose best.pt). `motionprior eval`
    defaults to seed 1234, so a final evaluation never reuses the selection episodes."""
    stop_at_dtw: float = 0.0
    """Stop at the first periodic evaluation with DTW pose error (heading frame) <= this (m)
    and no falls (0: never); for samples-to-threshold measurements."""
    checkpoint_every: int = 25
    """Iterations between checkpoints (the last one is always written)."""
    final_checkpoints: int = 5
    """Slim policies kept in RUN/final/, evenly spaced over the last `final_span` of the
    sample budget, the last at its end (0: none): the mean of their evaluations is the run's
    final performance (`compare`), so one checkpoint's luck does not decide it."""
    final_span: float = 0.1
    """Fraction of the sample budget that the final checkpoints span (0.1: the last 10 %)."""
    seed: int = 0
    """Seed of every random generator."""
    device: str = "cpu"
    """Torch device of the networks."""
    torch_threads: int = 0
    """Torch intra-op threads (0: torch's default). Pass 1 when several runs share the cores:
    then torch's pool fights MuJoCo's threads (6x slower measured on 2 loaded cores); alone
    on 2 quiet cores the default was faster (10.1k vs 8.2k samples/s)."""
    policy_ema: float = 0.98
    """Decay per iteration of an exponential moving average of the policy's weights (and its
    observation normaliser), the policy that periodic evaluations score and that final
    checkpoints and policy.pt hold (0: none; the trained weights themselves). Training itself
    is unchanged. 0.98 (about the last 50 updates) held the walk's world-axes DTW steadier
    than the trained weights in every efficiency run (results/efficiency)."""
    anneal_span: float = 0.0
    """Fraction of the sample budget, at its end, over which PPO's KL target falls linearly
    to `anneal_to` of its value (0: none): smaller policy steps as the run ends, so its
    final checkpoints differ less."""
    anneal_to: float = 0.1
    """The KL target's factor at the budget's end when `anneal_span` > 0."""
    anneal_disc: bool = False
    """Also scale the discriminators' learning rate by the same factor, so that the style
    reward the policy settles on stops moving too."""
    style_termination: float = 0.0
    """End an episode when its style reward r_S stays below this for
    `style_termination_steps` steps in a row (0: never; AMP runs only). Periodic and final
    evaluations never end episodes this way."""
    style_termination_steps: int = 10
    """Steps of low style reward that end an episode when `style_termination` > 0."""
    env: EnvConfig = field(default_factory=EnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    disc: DiscriminatorConfig = field(default_factory=DiscriminatorConfig)
    weighting: WeightingConfig = field(default_factory=WeightingConfig)

    schema: int = CONFIG_SCHEMA
    """Version of this config's keys (CONFIG_SCHEMA); a newer one is refused, an older one
    read with its version's values for the keys it lacks. Configs written before the field
    existed are version 1."""

    @property
    def sample_budget(self) -> int | None:
        """The run's end in samples (None: it ends by wall-clock)."""
        return None if self.max_samples >= UNBOUNDED_SAMPLES else self.max_samples

    def __post_init__(self) -> None:
        if isinstance(self.schema, bool) or not 1 <= self.schema <= CONFIG_SCHEMA:
            raise ValueError(f"config schema {self.schema} is not one this motionprior reads "
                             f"(1 to {CONFIG_SCHEMA}); upgrade motionprior")
        if self.final_checkpoints < 0:
            raise ValueError(f"final_checkpoints must be >= 0, got {self.final_checkpoints}")
        if not 0.0 <= self.policy_ema < 1.0:
            raise ValueError(f"policy_ema must be in [0, 1), got {self.policy_ema}")
        if not 0.0 <= self.anneal_span <= 1.0 or not 0.0 < self.anneal_to <= 1.0:
            raise ValueError(f"anneal_span must be in [0, 1] and anneal_to in (0, 1], got "
                             f"{self.anneal_span} and {self.anneal_to}")
        if self.style_termination < 0 or self.style_termination_steps < 1:
            raise ValueError("style_termination must be >= 0 and style_termination_steps >= 1")
        if self.style_termination and self.reward != "amp":
            raise ValueError(f"style_termination needs reward 'amp' (its discriminators score "
                             f"the style), got reward {self.reward!r}")
        if not 0.0 <= self.final_span < 1.0:
            raise ValueError(f"final_span must be in [0, 1), got {self.final_span}")


def config_to_yaml(cfg: TrainConfig) -> str:
    """The resolved config as YAML (saved beside each run and inside its checkpoints)."""
    return yaml.safe_dump(json.loads(json.dumps(asdict(cfg), default=str)), sort_keys=False)


def config_from_yaml(text: str, source: str | Path = "<config>") -> TrainConfig:
    """Inverse of `config_to_yaml`; `source` names the file in errors."""
    try:
        data = yaml.safe_load(text)
    except (yaml.YAMLError, ValueError, RecursionError) as e:
        # ValueError: a malformed timestamp (seed: 2020-13-45); RecursionError: deep nesting
        raise ConfigError(source, f"invalid YAML ({e.__class__.__name__})") from None
    if isinstance(data, dict) and data.get("schema", 1) == 1:  # written before schema 2
        data = {**SCHEMA_1_VALUES, "schema": 1, **data}
    return from_dict(TrainConfig, data, source)


def read_config(path: Path) -> TrainConfig:
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(path, "file not found") from None
    except (UnicodeDecodeError, IsADirectoryError):
        raise ConfigError(path, "not a text file") from None
    return config_from_yaml(text, path)


def suggest(key: str, names: list[str], nested: dict[str, list[str]] | None = None
            ) -> str | None:
    """The known name a mistyped or renamed key most likely meant: the closest spelling, else
    a field of the nested section the key names (`disc_steps` -> `disc.steps_per_iter`), else
    the name sharing most of its words (`disc.disc_steps` -> `steps_per_iter`)."""
    head, _, rest = str(key).partition("_")
    if nested and head in nested and rest:
        inner = suggest(rest, nested[head])
        if inner:
            return f"{head}.{inner}"
    close = closest(key, names)
    if close:
        return close
    words = set(str(key).split("_"))
    shared = [(len(words & set(n.split("_"))), n) for n in names]
    best = max(shared, default=(0, None))
    return best[1] if best[0] else None


def from_dict(cls: type, data: Any, source: str | Path, prefix: str = ""):
    """Build a (nested) dataclass from plain data, strictly: unknown keys and wrong types are
    errors; keys that are absent keep their defaults."""
    where = prefix.rstrip(".") or "the config"
    if not isinstance(data, dict):
        raise ConfigError(source, f"{where} must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    kwargs = {}
    for key, value in data.items():
        if key not in names:
            nested = {f.name: [g.name for g in dataclasses.fields(hints[f.name])]
                      for f in dataclasses.fields(cls) if dataclasses.is_dataclass(hints[f.name])}
            close = suggest(key, names, nested)
            hint = f" (did you mean {prefix}{close}?)" if close else ""
            raise ConfigError(source, f"unknown key {prefix}{key}{hint}")
        kwargs[key] = _coerce(hints[key], value, source, prefix + key)
    try:
        return cls(**kwargs)
    except ValueError as e:  # a dataclass's own __post_init__ checks
        raise ConfigError(source, f"{where}: {e}") from None


def _coerce(hint: Any, v: Any, source: str | Path, key: str) -> Any:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if dataclasses.is_dataclass(hint):
        return from_dict(hint, v, source, key + ".")
    if origin in (typing.Union, types.UnionType):
        if v is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1:
            return _coerce(inner[0], v, source, key)
    if origin is Literal:
        if v not in args:
            choices = ", ".join(repr(a) for a in args)
            raise ConfigError(source, f"{key} is {v!r}; expected one of {choices}")
        return v
    if origin is tuple:
        if not isinstance(v, (list, tuple)):
            raise ConfigError(source, f"{key} must be a list, got {type(v).__name__}")
        item = args[0]
        return tuple(_coerce(item, x, source, f"{key}[{i}]") for i, x in enumerate(v))
    if hint is bool:
        if not isinstance(v, bool):
            raise ConfigError(source, f"{key} must be true or false, got {v!r}")
        return v
    if hint is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ConfigError(source, f"{key} must be an integer, got {v!r}")
        return v
    if hint is float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(source, f"{key} must be a finite number, got {v!r}")
        return float(v)
    if hint is str:
        if not isinstance(v, str):
            raise ConfigError(source, f"{key} must be a string, got {v!r}")
        return v
    if hint is Path:
        if not isinstance(v, str):
            raise ConfigError(source, f"{key} must be a path string, got {v!r}")
        return Path(v)
    raise ConfigError(source, f"{key}: unsupported config type {hint!r}")


def apply_overrides(cfg: TrainConfig, overrides: tuple[str, ...]) -> tuple[TrainConfig, dict]:
    """`field.sub=value` overrides (values parsed as YAML) -> (new config, {field: value})."""
    data = json.loads(json.dumps(asdict(cfg), default=str))
    changed: dict[str, Any] = {}
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ConfigError("--override", f"{item!r} is not FIELD=VALUE")
        key = key.replace("-", "_")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ConfigError("--override", f"{item!r}: value is not valid YAML") from None
        node, parts = data, key.split(".")
        for p in parts[:-1]:
            if not isinstance(node.get(p), dict):
                raise ConfigError("--override", f"unknown key {key}")
            node = node[p]
        if parts[-1] not in node:
            close = suggest(parts[-1], list(node))
            hint = f" (did you mean {'.'.join([*parts[:-1], close])}?)" if close else ""
            raise ConfigError("--override", f"unknown key {key}{hint}")
        node[parts[-1]] = value
        changed[key] = value
    return from_dict(TrainConfig, data, "--override"), changed


def config_diff(a: TrainConfig, b: TrainConfig) -> dict[str, tuple[Any, Any]]:
    """{dotted field: (a value, b value)} for every field that differs."""
    def flat(d: dict, prefix: str = "") -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k: v})
        return out

    fa, fb = (flat(json.loads(json.dumps(asdict(c), default=str))) for c in (a, b))
    return {k: (fa.get(k), fb.get(k)) for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)}
