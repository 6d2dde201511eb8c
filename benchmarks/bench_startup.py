"""Start-up time of the CLI, as the difference to a bare ``python -c "import numpy"``.

``python benchmarks/bench_startup.py [--quick] [--repeat N] [--compare-src DIR]``: runs each
command as a fresh subprocess, interleaved round-robin (so machine load hits all of them alike),
and reports the median wall time and the median minus the bare-numpy median. Targets (issue
#11): ``--help`` and ``config show`` within 0.3 s, ``design`` within 0.6 s of bare numpy.

``--compare-src DIR`` also runs the same commands from another source tree (``DIR`` holding
``gpcdrive/``, e.g. ``git archive <commit> src | tar -x -C /tmp/old`` then
``--compare-src /tmp/old/src``) in the same interleaved rounds: before/after side by side.

Also records which heavy modules each command imported (numba, python-control, matplotlib,
scipy): a probe runs the command in-process and prints the ones in ``sys.modules``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write  # noqa: E402

PY = sys.executable
GPCDRIVE = [PY, "-c", "from gpcdrive.cli.main import main; main()"]

CASES: list[tuple[str, list[str], float | None]] = [
    # (label, argv, target over bare numpy in s)
    ('python -c "import numpy"', [PY, "-c", "import numpy"], None),
    ("gpcdrive --help", [*GPCDRIVE, "--help"], 0.3),
    ("gpcdrive config show", [*GPCDRIVE, "config", "show"], 0.3),
    ("gpcdrive design", [*GPCDRIVE, "design"], 0.6),
]

HEAVY = ("numba", "control", "matplotlib", "scipy")


def _run(argv: list[str], pythonpath: str | None = None) -> float:
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "0"}
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    t0 = time.perf_counter()
    r = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{argv} exited {r.returncode}")
    return dt


def _heavy_modules(args: list[str], pythonpath: str | None = None) -> list[str]:
    """Heavy modules in sys.modules after running the command in-process."""
    code = (
        "import sys, contextlib, io\n"
        "from gpcdrive.cli.main import cli\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        f"        cli({args!r}, standalone_mode=False)\n"
        "    except SystemExit:\n"
        "        pass\n"
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    env = {**os.environ, **({"PYTHONPATH": pythonpath} if pythonpath else {})}
    out = subprocess.run([PY, "-c", code], capture_output=True, text=True,
                         env=env).stdout.strip()
    return [m for m in out.split(",") if m]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="5 rounds instead of 15")
    ap.add_argument("--repeat", type=int, default=None)
    ap.add_argument("--name", default="startup", help="results file stem")
    ap.add_argument("--compare-src", default=None, metavar="DIR",
                    help="also time the commands from this source tree (PYTHONPATH=DIR)")
    ap.add_argument("--compare-label", default="before", help="label of --compare-src")
    a = ap.parse_args()
    repeat = a.repeat or (5 if a.quick else 15)
    variants: list[tuple[str, str | None]] = [("this tree", None)]
    if a.compare_src:
        variants.append((a.compare_label, str(Path(a.compare_src).resolve())))
    cases = [(label if pp is None or label.startswith("python") else f"{label} ({name})",
              argv, target, pp)
             for name, pp in variants for label, argv, target in CASES
             if pp is None or not label.startswith("python")]
    for _, argv, _, pp in cases:  # warm the byte-code and numba caches once
        _run(argv, pp)
    times: dict[str, list[float]] = {c[0]: [] for c in cases}
    for _ in range(repeat):
        for label, argv, _, pp in cases:
            times[label].append(_run(argv, pp))
    base = statistics.median(times[cases[0][0]])
    rows = []
    results = []
    for label, argv, target, pp in cases:
        med = statistics.median(times[label])
        over = med - base
        heavy = _heavy_modules(argv[3:], pp) if argv[:3] == GPCDRIVE else []
        ok = None if target is None else over <= target
        results.append({"command": label, "source": pp or "this tree", "median_s": med,
                        "over_numpy_s": over, "target_over_numpy_s": target,
                        "meets_target": ok, "heavy_modules_imported": heavy,
                        "runs_s": times[label]})
        rows.append([label, med, over if target is not None else "—",
                     "—" if target is None else f"≤ {target}",
                     "—" if ok is None else ("yes" if ok else "NO"),
                     ", ".join(heavy) or "none"])
    write(a.name, {"repeat": repeat, "command": " ".join(sys.argv), "results": results},
          [(f"Start-up time (median of {repeat} interleaved runs)",
            ["command", "median (s)", "minus bare numpy (s)", "target (s)", "meets",
             "heavy modules imported"], rows)])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
