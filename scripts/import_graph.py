"""Package-level import graph of motionprior, and the layering rules it must obey.

    python scripts/import_graph.py          # prints the graph; exit 1 if a rule is broken

Every `import motionprior.X...` / `from motionprior.X... import` in a file of package P (at
module level or inside a function: lazy imports count too) is an edge P -> X. Rules: no cycle
between packages; `amp` does not import `rl` (nor `rl` `amp`); `motion` imports neither `eval`,
`env`, `sim` nor `retarget`; `retarget` (IK on the simulator's model) sits above `sim` and below
`env` and `train`; no source file over 400 lines.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path


def _source() -> Path:
    """The checkout's source tree, else the installed package (a `pip install .`)."""
    here = Path(__file__).resolve().parents[1] / "src" / "motionprior"
    if here.is_dir():
        return here
    import importlib.util

    spec = importlib.util.find_spec("motionprior")
    return Path(spec.origin).parent


SRC = _source()
FORBIDDEN = {("amp", "rl"), ("rl", "amp"), ("motion", "eval"), ("motion", "env"),
             ("motion", "sim"), ("motion", "retarget"), ("sim", "retarget"),
             ("retarget", "env"), ("retarget", "train")}
MAX_LINES = 400


def package_of(path: Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem  # top-level modules: own node


def edges() -> dict[str, dict[str, list[str]]]:
    """{package: {imported package: [files]}}"""
    graph: dict[str, dict[str, list[str]]] = {}
    for f in sorted(SRC.rglob("*.py")):
        src = package_of(f)
        graph.setdefault(src, {})
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            names = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            for name in names:
                parts = name.split(".")
                if parts[0] == "motionprior" and len(parts) > 1 and parts[1] != src:
                    graph[src].setdefault(parts[1], []).append(str(f.relative_to(SRC)))
    return graph


def cycles(graph: dict[str, dict[str, list[str]]]) -> list[list[str]]:
    found, state = [], {}

    def visit(node: str, stack: list[str]) -> None:
        state[node] = "open"
        for nxt in graph.get(node, {}):
            if state.get(nxt) == "open":
                found.append(stack[stack.index(nxt):] + [nxt] if nxt in stack else [node, nxt])
            elif nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = "done"

    for n in sorted(graph):
        if n not in state:
            visit(n, [n])
    return found


def main() -> int:
    graph = edges()
    for src in sorted(graph):
        print(f"{src:<11} -> {', '.join(sorted(graph[src])) or '(nothing)'}")
    problems = [f"cycle: {' -> '.join(c)}" for c in cycles(graph)]
    problems += [f"forbidden import {a} -> {b} in {', '.join(graph[a][b])}"
                 for a, b in sorted(FORBIDDEN) if b in graph.get(a, {})]
    problems += [f"{f.relative_to(SRC)}: {n} lines (> {MAX_LINES})"
                 for f in sorted(SRC.rglob("*.py"))
                 if (n := len(f.read_text().splitlines())) > MAX_LINES]
    for p in problems:
        print(f"rule broken: {p}")
    print("layering: ok" if not problems else f"layering: {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
