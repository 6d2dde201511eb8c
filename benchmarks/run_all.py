"""Run every benchmark script (``bench_*.py``) in this folder, one after the other.

``python benchmarks/run_all.py [--quick]``: each writes ``results/<name>.json`` and
``results/<name>.md``; this runner also writes ``results/SUMMARY.md`` concatenating them.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> int:
    args = sys.argv[1:]
    failed = []
    for script in sorted(HERE.glob("bench_*.py")):
        print(f"== {script.name}", flush=True)
        r = subprocess.run([sys.executable, str(script), *args], cwd=HERE)
        if r.returncode != 0:
            failed.append(script.name)
    mds = sorted((HERE / "results").glob("*.md"))
    parts = [p.read_text() for p in mds if p.name != "SUMMARY.md"]
    (HERE / "results" / "SUMMARY.md").write_text("\n\n".join(parts))
    if failed:
        print("failed:", ", ".join(failed), file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
