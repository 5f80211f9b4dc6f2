"""Writers of bad files for the hostile-input battery: each starts from a valid file
(the built-in walk, a tiny poselib dict, a policy checkpoint) and breaks it in one way."""

from __future__ import annotations

import copy
import json
import os
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from motionprior.characters import humanoid28 as H
from motionprior.motion.io import load_motion
from motionprior.rl.ppo import build_policy
from motionprior.train.checkpoint import save_checkpoint
from motionprior.train.config import TrainConfig, config_to_yaml

WALK = load_motion("walk")
WALK_TEXT = Path(WALK.source).read_text()
WALK_JSON = json.loads(WALK_TEXT)
PNG = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x00\x10\x00\x00\x00\x10\x08\x06\x00\x00\x00"
RANDOM = b"\xff\xfe" + bytes(np.random.default_rng(0).integers(0, 256, 510, dtype=np.uint8))
OBS = 10  # observation width of the directly-built policies (the CLI test uses the real one)
KNEE_COL = 1 + 3 + 4 + 4 + 4 + 4  # DeepMimic column of right_knee: after chest, neck, hip
Writer = Callable[[Path], Path]


# --------------------------------------------------------------------------- writers


def _raw(name: str, data: bytes | Callable[[], bytes]) -> Writer:
    def write(tmp: Path) -> Path:
        (tmp / name).write_bytes(data() if callable(data) else data)
        return tmp / name
    return write


def _dm(mutate: Callable[[dict], Any], token: str | None = None) -> Writer:
    """The walk clip's JSON, mutated; a "@TOKEN@" string value is then replaced by the raw
    JSON text `token` (for literals json.dumps cannot write, like 1e400)."""
    def write(tmp: Path) -> Path:
        d = copy.deepcopy(WALK_JSON)
        mutate(d)
        text = json.dumps(d)
        if token is not None:
            text = text.replace('"@TOKEN@"', token)
        (tmp / "clip.txt").write_text(text)
        return tmp / "clip.txt"
    return write


def _frame(i: int, j: int, value: Any) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        d["Frames"][i][j] = value
    return mutate


def _frames(fn: Callable[[list], None]) -> Callable[[dict], None]:
    return lambda d: fn(d["Frames"])


def _walk_arrays() -> dict[str, np.ndarray]:
    return {"format": np.array("motionprior-motion"), "version": np.array(1),
            "name": np.array(WALK.name), "source": np.array(WALK.source),
            "fps": np.array(WALK.fps), "loop": np.array(True), "root_pos": WALK.root_pos,
            "root_quat": WALK.root_quat, "joint_pos": WALK.joint_pos, "fixes": np.array("[]")}


def _npz(**changes: Any) -> Writer:
    """The walk as .npz with some arrays replaced (callables get the walk's array)."""
    def write(tmp: Path) -> Path:
        data = _walk_arrays()
        for k, v in changes.items():
            data[k] = v(data[k].copy()) if callable(v) else v
        np.savez(tmp / "clip.npz", **data)
        return tmp / "clip.npz"
    return write


def _set_rows(rows: slice | int, col: int | slice, value: float) -> Callable:
    def f(a: np.ndarray) -> np.ndarray:
        a[rows, col] = value
        return a
    return f


def _add_rows(rows: slice | int, col: int, value: float) -> Callable:
    def f(a: np.ndarray) -> np.ndarray:
        a[rows, col] += value
        return a
    return f


def _wrap(a: np.ndarray) -> dict:
    return {"arr": a, "context": {"dtype": str(a.dtype)}}


def _amp_dict(t: int = 10) -> OrderedDict:
    """A poselib SkeletonMotion of the 15-body AMP humanoid: standing, sliding forward."""
    rot = np.tile(np.array([0, 0, 0, 1], np.float32), (t, len(H.BODIES), 1))  # xyzw identity
    root = np.stack([np.linspace(0, 0.3, t), np.zeros(t), np.full(t, 0.9)], 1).astype(np.float32)
    parents = [-1] + [H.BODY_NAMES.index(b.parent) for b in H.BODIES[1:]]
    return OrderedDict(
        rotation=_wrap(rot), root_translation=_wrap(root),
        skeleton_tree=OrderedDict(
            node_names=list(H.BODY_NAMES), parent_indices=_wrap(np.array(parents, np.int64)),
            local_translation=_wrap(np.array([b.pos for b in H.BODIES], np.float32))),
        is_local=True, fps=np.array(30), __name__="SkeletonMotion")


def _npy(mutate: Callable[[OrderedDict], Any]) -> Writer:
    def write(tmp: Path) -> Path:
        d = _amp_dict()
        mutate(d)
        np.save(tmp / "clip.npy", np.array(d, dtype=object), allow_pickle=True)
        return tmp / "clip.npy"
    return write


def _rot(frame: int, body: int, xyzw: list[float]) -> Callable[[OrderedDict], None]:
    def mutate(d: OrderedDict) -> None:
        d["rotation"]["arr"][frame, body] = xyzw
    return mutate


def _root(fn: Callable[[np.ndarray], None]) -> Callable[[OrderedDict], None]:
    return lambda d: fn(d["root_translation"]["arr"])


def _key(key: str, value: Any) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        d[key] = value
    return mutate


def _spin_dict(d: OrderedDict) -> None:
    """Half a turn of the root every frame at 5000 fps: 15708 rad/s."""
    d["fps"] = np.array(5000)
    d["rotation"]["arr"][1::2, 0] = [0, 0, 1, 0]
    d["root_translation"]["arr"][:] = [0, 0, 0.9]


def _payload(num_obs: int = OBS) -> dict:
    cfg = TrainConfig()
    policy = build_policy(cfg.ppo, num_obs, H.NUM_DOF)
    return {"format": "motionprior-policy", "version": 1, "config": config_to_yaml(cfg),
            "trainer": {"ppo": {"policy": policy.state_dict()}, "samples": 0, "iteration": 0}}


def _ckpt(mutate: Callable[[dict], Any] = lambda p: None, payload: Any = None) -> Writer:
    def write(tmp: Path) -> Path:
        p = _payload() if payload is None else payload
        mutate(p)
        save_checkpoint(tmp / "policy.pt", p)
        return tmp / "policy.pt"
    return write


def _weights(fn: Callable[[dict], None]) -> Callable[[dict], None]:
    return lambda p: fn(p["trainer"]["ppo"]["policy"])


def _setw(key: str, value: Any) -> Callable[[dict], None]:
    def fn(w: dict) -> None:
        w[key] = value
    return _weights(fn)


def _nan_weight(w: dict) -> None:
    w["actor.0.weight"][3, 2] = float("nan")


class _RunsCode:
    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (os.system, (f"touch {self.marker}",))  # what a plain unpickler would run


def _evil_ckpt(tmp: Path) -> Path:
    p = _payload()
    p["trainer"]["ppo"]["policy"]["hook"] = _RunsCode(str(tmp / "pwned"))
    torch.save(p, tmp / "policy.pt")
    return tmp / "policy.pt"


def _evil_npy(tmp: Path) -> Path:
    d = _amp_dict()
    d["rotation"]["context"] = _RunsCode(str(tmp / "pwned"))
    np.save(tmp / "clip.npy", np.array(d, dtype=object), allow_pickle=True)
    return tmp / "clip.npy"


def _text(name: str, text: str) -> Writer:
    def write(tmp: Path) -> Path:
        (tmp / name).write_text(text)
        return tmp / name
    return write


def _half(writer: Writer) -> Writer:
    """A valid file cut in half (a truncated download)."""
    def write(tmp: Path) -> Path:
        path = writer(tmp)
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
        return path
    return write


