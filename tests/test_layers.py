"""The package layering (scripts/import_graph.py) holds: no cycles, no forbidden imports,
no file over 400 lines."""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "import_graph.py"


def test_import_graph_obeys_the_layering(capsys):
    mod = runpy.run_path(str(SCRIPT))
    assert mod["main"]() == 0, capsys.readouterr().out
    graph = mod["edges"]()
    assert "rl" not in graph["amp"] and "amp" not in graph["rl"]
    assert {"eval", "env", "sim"}.isdisjoint(graph["motion"])


def test_cycle_detection_finds_a_cycle():
    cycles = runpy.run_path(str(SCRIPT))["cycles"]
    assert cycles({"a": {"b": []}, "b": {"c": []}, "c": {"a": []}}) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b": []}, "b": {}, "c": {"a": []}}) == []


def test_no_tracked_file_is_large() -> None:
    """Full checkpoints (68 MB), TensorBoard logs and other run output stay out of git: a
    submission has a size limit, and every committed number comes from small artifacts."""
    import subprocess

    root = Path(__file__).resolve().parents[1]
    listed = subprocess.run(["git", "-C", str(root), "ls-files", "-z"], capture_output=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    files = [root / f for f in listed.stdout.decode().split("\0") if f]
    large = [(str(f.relative_to(root)), f.stat().st_size) for f in files
             if f.is_file() and f.stat().st_size > 8 * 2**20]
    assert not large, f"tracked files over 8 MiB: {large}"
    assert not [f for f in files if "/tb/" in str(f)]  # TensorBoard logs
