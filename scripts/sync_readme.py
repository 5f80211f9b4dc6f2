"""Copy generated summaries into README.md: every block

    <!-- generated from PATH -->
    ...
    <!-- end generated -->

gets PATH's text (a path from the repository root, e.g. a comparison's summary.md, which
`motionprior compare` writes). tests/test_readme.py checks that every block is its file.

    python scripts/sync_readme.py          # rewrite README.md in place
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- generated from (\S+) -->\n)(.*?)(<!-- end generated -->)", re.S)


def synced(readme: str, root: Path = ROOT) -> str:
    """README text with every generated block replaced by its file's text."""
    def fill(m: re.Match) -> str:
        path = root / m.group(2)
        if not path.is_file():
            raise FileNotFoundError(f"README.md: block names {m.group(2)}, which does not exist")
        return m.group(1) + path.read_text() + m.group(4)

    return BLOCK.sub(fill, readme)


def main() -> int:
    readme = ROOT / "README.md"
    try:
        text = synced(readme.read_text())
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    readme.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
