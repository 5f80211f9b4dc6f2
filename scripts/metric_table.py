"""Chosen metrics of a run at evenly spaced iterations, as a markdown table.

    python scripts/metric_table.py RUN KEY [KEY ...] [--rows 8] [--window 10]

Each cell is the mean over the `window` logged iterations ending at that row (so a noisy
per-iteration metric reads as its level); rows are spread evenly over the run, the last row
ending at its last iteration. Keys missing from a row are skipped in its mean.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("keys", nargs="+")
    p.add_argument("--rows", type=int, default=8)
    p.add_argument("--window", type=int, default=10)
    a = p.parse_args()
    rows = [json.loads(x) for x in (a.run / "metrics.jsonl").read_text().splitlines() if x]
    missing = [k for k in a.keys if not any(k in r for r in rows)]
    if missing:
        print(f"error: {a.run / 'metrics.jsonl'}: no metric {', '.join(missing)}", file=sys.stderr)
        sys.exit(2)
    ends = sorted({round((i + 1) * len(rows) / a.rows) for i in range(a.rows)})
    print("| iteration | samples | " + " | ".join(a.keys) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in a.keys) + " |")
    for end in ends:
        win = rows[max(0, end - a.window):end]
        cells = []
        for k in a.keys:
            vals = [r[k] for r in win if k in r and math.isfinite(r[k])]
            cells.append(f"{sum(vals) / len(vals):.3f}" if vals else "–")
        last = win[-1]
        print(f"| {last['iteration']} | {last['samples']:,} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
