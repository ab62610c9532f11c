"""The realism grid of issue 21: now ``tankctl study realism`` (tankctl/experiments/realism.py).

    python scripts/realism_grid.py [--gains default] [--quick] [--json] ...

Kept as a thin wrapper so older notes keep working; it passes its arguments on.
"""

from __future__ import annotations

import sys

from tankctl.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["study", "realism", *sys.argv[1:]]))
