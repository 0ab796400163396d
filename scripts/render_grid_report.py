"""Re-render report.md and figures/ of a grid reproduction from its results.json (no training).

Usage: python scripts/render_grid_report.py [DIR]   (default results/grid)
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from steerable.grid_report import write_grid_report

ROOT = Path(__file__).resolve().parent.parent

if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "results" / "grid"
    results = json.loads((folder / "results.json").read_text())
    shown = os.path.relpath(folder, ROOT) if folder.resolve().is_relative_to(ROOT) else str(folder)
    report = write_grid_report(results, folder, command=f"steerable reproduce grid --out {shown}")
    sys.stdout.write(f"wrote {report}\n")
