"""BVH (Biovision hierarchy) files: a strict reader, forward kinematics and a writer.

Conventions (those of Blender's and most tools' importers):
- a joint's local transform is a translation, then its rotation channels composed in the
  order they are listed: ``CHANNELS 3 Zrotation Xrotation Yrotation`` is R = Rz Rx Ry, angles
  in degrees (intrinsic rotations about the joint's moving axes);
- the translation is the joint's OFFSET, or, where the joint has position channels, the offset
  plus those channels (roots usually have a zero offset, so the channels are its position);
- an ``End Site`` adds a point at its offset from its joint, and no channels.

Lengths stay in the file's units; callers scale. Everything the reader does not understand is
a `MotionFileError` naming the file and the line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionprior.motion.errors import MotionFileError

CHANNEL_NAMES = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
MAX_OFFSET = 1e5  # any real skeleton's bone is far shorter, in any unit
MAX_JOINTS = 1000


@dataclass(frozen=True)
class BvhJoint:
    name: str
    parent: int  # index into `Bvh.joints`; -1 for the root
    offset: np.ndarray  # (3,)
    channels: tuple[str, ...]
    end_site: np.ndarray | None  # (3,) offset of its End Site, if it has one


@dataclass(frozen=True)
class Bvh:
    joints: tuple[BvhJoint, ...]
    frame_time: float
    values: np.ndarray  # (T, total channels), in the joints' order

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def num_frames(self) -> int:
        return int(self.values.shape[0])

    def channel_slices(self) -> list[slice]:
        out, i = [], 0
        for j in self.joints:
            out.append(slice(i, i + len(j.channels)))
            i += len(j.channels)
        return out


def axis_rotation(axis: str, degrees: np.ndarray) -> np.ndarray:
    """(T,) angles about 'X', 'Y' or 'Z' -> (T, 3, 3) rotation matrices."""
    a = np.deg2rad(degrees)
    c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    rows = {"X": ((i, o, o), (o, c, -s), (o, s, c)), "Y": ((c, o, s), (o, i, o), (-s, o, c)),
            "Z": ((c, -s, o), (s, c, o), (o, o, i))}[axis]
    return np.stack([np.stack(r, -1) for r in rows], -2)


def forward_kinematics(bvh: Bvh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World joint positions (T, J, 3), rotations (T, J, 3, 3) and End Site positions
    (T, E, 3) in the order of the joints that have one."""
    t = bvh.num_frames
    pos = np.zeros((t, len(bvh.joints), 3))
    rot = np.zeros((t, len(bvh.joints), 3, 3))
    ends = []
    for k, (joint, sl) in enumerate(zip(bvh.joints, bvh.channel_slices(), strict=True)):
        local_r = np.broadcast_to(np.eye(3), (t, 3, 3)).copy()
        trans = np.broadcast_to(joint.offset, (t, 3)).copy()
        for c, name in enumerate(joint.channels):
            v = bvh.values[:, sl.start + c]
            axis = "XYZ".index(name[0])
            if name.endswith("position"):
                trans[:, axis] += v
            else:
                local_r = local_r @ axis_rotation(name[0], v)
        if joint.parent < 0:
            pos[:, k], rot[:, k] = trans, local_r
        else:
            pr = rot[:, joint.parent]
            pos[:, k] = pos[:, joint.parent] + np.einsum("tij,tj->ti", pr, trans)
            rot[:, k] = pr @ local_r
        if joint.end_site is not None:
            ends.append(pos[:, k] + np.einsum("tij,j->ti", rot[:, k], joint.end_site))
    end = np.stack(ends, 1) if ends else np.zeros((t, 0, 3))
    return pos, rot, end


class _Tokens:
    """Whitespace-separated tokens with their line numbers, for error messages."""

    def __init__(self, path: Path, text: str):
        self.path = path
        self.items = [(tok, n) for n, line in enumerate(text.splitlines(), 1)
                      for tok in line.split()]
        self.i = 0

    def error(self, problem: str) -> MotionFileError:
        line = self.items[min(self.i, len(self.items) - 1)][1] if self.items else 1
        return MotionFileError(self.path, f"line {line}: {problem}")

    def next(self, what: str) -> str:
        if self.i >= len(self.items):
            raise self.error(f"file ends where {what} was expected")
        self.i += 1
        return self.items[self.i - 1][0]

    def expect(self, word: str) -> None:
        got = self.next(repr(word))
        if got != word:
            self.i -= 1
            raise self.error(f"expected {word!r}, found {got!r}")

    def number(self, what: str) -> float:
        tok = self.next(what)
        try:
            x = float(tok)
        except ValueError:
            self.i -= 1
            raise self.error(f"{what} is not a number: {tok!r}") from None
        if not np.isfinite(x):
            self.i -= 1
            raise self.error(f"{what} is not finite: {tok!r}")
        return x

    def offset(self) -> np.ndarray:
        self.expect("OFFSET")
        off = np.array([self.number("an OFFSET value") for _ in range(3)])
        if np.abs(off).max() > MAX_OFFSET:
            self.i -= 1
            raise self.error(f"absurd OFFSET {off.tolist()} (over {MAX_OFFSET:g})")
        return off


def _joint(tok: _Tokens, joints: list[BvhJoint], parent: int) -> None:
    name = tok.next("a joint name")
    if name in {j.name for j in joints}:
        raise tok.error(f"joint {name!r} appears twice")
    if len(joints) >= MAX_JOINTS:
        raise tok.error(f"more than {MAX_JOINTS} joints")
    tok.expect("{")
    offset = tok.offset()
    tok.expect("CHANNELS")
    n_tok = tok.next("a channel count")
    if not n_tok.isdigit() or not 0 <= int(n_tok) <= 6:
        raise tok.error(f"channel count must be 0..6, found {n_tok!r}")
    channels = tuple(tok.next("a channel name") for _ in range(int(n_tok)))
    for c in channels:
        if c not in CHANNEL_NAMES:
            raise tok.error(f"joint {name!r}: unknown channel {c!r} (CHANNELS says {n_tok})")
    if len(set(channels)) != len(channels):
        raise tok.error(f"joint {name!r}: a channel is listed twice")
    index = len(joints)
    joints.append(BvhJoint(name, parent, offset, channels, None))
    while True:
        word = tok.next("JOINT, End Site or '}'")
        if word == "}":
            return
        if word == "JOINT":
            _joint(tok, joints, index)
        elif word == "End":
            tok.expect("Site")
            tok.expect("{")
            site = tok.offset()
            tok.expect("}")
            if joints[index].end_site is not None:
                raise tok.error(f"joint {name!r} has two End Sites")
            j = joints[index]
            joints[index] = BvhJoint(j.name, j.parent, j.offset, j.channels, site)
        else:
            tok.i -= 1
            raise tok.error(f"expected JOINT, End Site or '}}', found {word!r}")


def parse_bvh(text: str, path: str | Path = "<bvh>") -> Bvh:
    """Parse BVH text strictly (see the module docstring)."""
    tok = _Tokens(Path(path), text)
    tok.expect("HIERARCHY")
    tok.expect("ROOT")
    joints: list[BvhJoint] = []
    _joint(tok, joints, -1)
    word = tok.next("MOTION")
    if word != "MOTION":
        tok.i -= 1
        raise tok.error(f"one ROOT per file: expected MOTION, found {word!r}")
    tok.expect("Frames:")
    frames = tok.number("the frame count")
    if frames != int(frames) or frames < 1:
        raise tok.error(f"frame count must be a positive integer, found {frames:g}")
    tok.expect("Frame")
    tok.expect("Time:")
    frame_time = tok.number("the frame time")
    if frame_time <= 0:
        raise tok.error(f"frame time must be positive, found {frame_time:g}")
    width = sum(len(j.channels) for j in joints)
    rest = tok.items[tok.i:]
    if len(rest) != int(frames) * width:
        lines = len({n for _, n in rest})
        raise MotionFileError(path, f"MOTION has {len(rest)} values on {lines} lines; "
                              f"{int(frames)} frames x {width} channels need "
                              f"{int(frames) * width}")
    try:
        values = np.array([float(v) for v, _ in rest]).reshape(int(frames), width)
    except ValueError:
        bad = next((v, n) for v, n in rest if not _is_float(v))
        raise MotionFileError(path, f"line {bad[1]}: motion value is not a number: "
                              f"{bad[0]!r}") from None
    if not np.all(np.isfinite(values)):
        raise MotionFileError(path, "MOTION holds non-finite values (nan or inf)")
    return Bvh(tuple(joints), frame_time, values)


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def load_bvh(path: str | Path) -> Bvh:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise MotionFileError(path, "file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise MotionFileError(path, f"cannot read file ({e.__class__.__name__})") from None
    return parse_bvh(text, path)


def format_bvh(bvh: Bvh, precision: int = 6) -> str:
    """BVH text of `bvh` (tab-indented, one frame per line)."""
    lines = ["HIERARCHY"]
    children: dict[int, list[int]] = {}
    for k, j in enumerate(bvh.joints):
        children.setdefault(j.parent, []).append(k)

    def num(x: float) -> str:
        return f"{x:.{precision}f}"

    def emit(k: int, depth: int) -> None:
        j, pad = bvh.joints[k], "\t" * depth
        lines.append(f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}")
        lines.append(pad + "{")
        lines.append(f"{pad}\tOFFSET {' '.join(num(x) for x in j.offset)}")
        lines.append(f"{pad}\tCHANNELS {len(j.channels)} {' '.join(j.channels)}".rstrip())
        for c in children.get(k, []):
            emit(c, depth + 1)
        if j.end_site is not None:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{",
                          f"{pad}\t\tOFFSET {' '.join(num(x) for x in j.end_site)}",
                          f"{pad}\t}}"])
        lines.append(pad + "}")

    if [k for k, j in enumerate(bvh.joints) if j.parent < 0] != [0]:
        raise ValueError("a BVH skeleton has one root, first")
    if any(j.parent >= k for k, j in enumerate(bvh.joints)):
        raise ValueError("BVH joints must come after their parents (depth-first order)")
    emit(0, 0)
    lines += ["MOTION", f"Frames: {bvh.num_frames}", f"Frame Time: {bvh.frame_time:.8f}"]
    lines += [" ".join(num(x) for x in row) for row in bvh.values]
    return "\n".join(lines) + "\n"
