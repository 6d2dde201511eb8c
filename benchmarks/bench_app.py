"""Latency of ``gpcdrive app``: control change -> all views redrawn, measured in the browser.

``python benchmarks/bench_app.py [--quick]`` starts the real app (subprocess, 127.0.0.1, free
port), drives the system Chromium headless with Playwright, and changes one control at a time
on the default design (kiel2010): N_p 600 <-> 601, λ 20 <-> 21, J_load ratio 1.0 <-> 1.1.
The page itself measures each update with ``performance.now()`` from the input event to the end
of drawing every view (``ms``), and to the next animation frame after it (``frame_ms``: the
frame that shows it); it also records the server's compute time, the fetch time (request +
compute + transfer + JSON parse) and the draw time. Target (issue #16): within 150 ms.

Writes results/app.json and results/app.md.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write  # noqa: E402

from gpcdrive.app.harness import launch_chromium, running_app  # noqa: E402

CHANGES = [("gpc.Np", "601", "600"), ("gpc.lam", "21.0", "20.0"),
           ("sim.J_load_ratio", "1.1", "1.0")]
TARGET_MS = 150.0


def _changes(page, n: int) -> list[dict]:
    recs = []
    for i in range(n):
        key, a, b = CHANGES[i % len(CHANGES)]
        value = a if (i // len(CHANGES)) % 2 == 0 else b
        before = page.evaluate("() => window.gpcApp.renders")
        page.fill(f'[data-key="{key}"]', value)
        page.wait_for_function(f"() => window.gpcApp.renders > {before} && "
                               "window.gpcApp.latencies.at(-1).frame_ms !== null",
                               timeout=30_000)
        recs.append(page.evaluate("() => window.gpcApp.latencies.at(-1)"))
        time.sleep(0.05)
    return recs


DRAG_JS = """async ([steps, dt]) => {
  const el = document.querySelector('[data-slider-for="gpc.Np"]');
  const r0 = window.gpcApp.renders;
  let last = 0;
  for (let k = 0; k < steps; k++) {
    el.value = String(500 + 10 * k);
    el.dispatchEvent(new Event('input'));
    last = performance.now();
    await new Promise((res) => setTimeout(res, dt));
  }
  while (window.gpcApp.inflight || window.gpcApp.pending || window.gpcApp.drawnAt < last) {
    await new Promise((res) => setTimeout(res, 5));
  }
  return {renders: window.gpcApp.renders - r0, final_ms: window.gpcApp.drawnAt - last};
}"""


def _drag(page, n: int, steps: int = 30, dt_ms: int = 16) -> list[dict]:
    """A slider dragged over ``steps`` positions, one input event every ``dt_ms``: how many
    renders it caused (coalescing) and the time from the last input to its views drawn."""
    return [page.evaluate(DRAG_JS, [steps, dt_ms]) for _ in range(n)]


def _stats(recs: list[dict], key: str) -> list[float]:
    xs = sorted(r[key] for r in recs)
    p90 = xs[min(len(xs) - 1, int(round(0.9 * (len(xs) - 1))))]
    return [statistics.median(xs), p90, xs[-1]]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    n = 12 if args.quick else 45
    from playwright.sync_api import sync_playwright  # noqa: PLC0415  (heavy)

    rows, payload = [], {"target_ms": TARGET_MS, "changes": n, "runs": {}}
    with running_app() as app, sync_playwright() as p:
        browser = launch_chromium(p)
        page = browser.new_page(viewport={"width": 1600, "height": 1000})
        page.goto(app["url"])
        page.wait_for_function("() => window.gpcApp && window.gpcApp.renders >= 1",
                               timeout=30_000)
        _changes(page, 3)  # warm the page's JIT and the server's caches
        for label, pi in (("default design", False), ("default design + PI overlay", True)):
            if pi:
                before = page.evaluate("() => window.gpcApp.renders")
                page.check("#opt-pi")
                page.wait_for_function(f"() => window.gpcApp.renders > {before}")
                _changes(page, 3)
            recs = _changes(page, n)
            within = sum(r["ms"] <= TARGET_MS for r in recs)
            payload["runs"][label] = {"records": recs, "within_target": within}
            for key, what in (("ms", "input -> views drawn"),
                              ("frame_ms", "input -> next frame"),
                              ("fetch_ms", "fetch (request, compute, transfer, parse)"),
                              ("server_ms", "server compute"), ("draw_ms", "draw all views")):
                med, p90, mx = _stats(recs, key)
                rows.append([label, what, med, p90, mx])
            rows.append([label, f"changes within {TARGET_MS:.0f} ms (input -> drawn)",
                         f"{within}/{n}", "", ""])
        drags = _drag(page, 3 if args.quick else 8)
        payload["drag"] = drags
        fin = sorted(d["final_ms"] for d in drags)
        rows.append(["N_p slider drag (30 inputs, 16 ms apart)",
                     "last input -> its views drawn", statistics.median(fin), "", fin[-1]])
        rows.append(["N_p slider drag (30 inputs, 16 ms apart)", "renders per drag (coalesced)",
                     statistics.median(d["renders"] for d in drags), "", ""])
        browser.close()
    with open("/proc/loadavg") as f:
        load = float(f.read().split()[0])
    payload["load_avg_1min"] = load
    write("app", payload, [
        ("Machine load", ["1-min load average at the end (2 cores, shared)"], [[load]]),
        (f"Latency of one control change, {n} changes (ms; median, p90, max)",
         ["view", "what", "median", "p90", "max"], rows),
    ])


if __name__ == "__main__":
    main()
