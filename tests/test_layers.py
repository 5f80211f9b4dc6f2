"""The package layering (scripts/import_graph.py) holds: no cycles, no forbidden imports,
no file over 400 lines."""

from __future__ import annotations

import runpy
from pathlib import Path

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
