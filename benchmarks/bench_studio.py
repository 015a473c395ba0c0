"""How quickly the studio answers a drag: from the browser's side, in headless chromium.

Usage::

    python benchmarks/bench_studio.py [--drags N] [--out FILE.json]

Opens the paper's ruleset (a copy) in the studio, selects ``e`` and drags the right breakpoint of
its ``Z`` term back and forth with synthetic pointer events on the terms canvas, ``--drags`` moves
(100 by default), each to a new value. For each move the page measures, with
``performance.now()``, the time from the pointer event to the animation frame after it has
redrawn everything the edit changes: the term curves, the 201 x 201 control surface with its
contours and no-fire map, the rule viewer and the validation messages (the server validates the
edited ruleset, compiles it and evaluates the grid in between). Two ways of dragging:

- ``settled``: one move at a time, the next once the page has redrawn (the latency of one edit);
- ``continuous``: a move every 16 ms (60 Hz) whatever the page is doing, as a hand drags; moves
  made while a request is in flight are sent together when it returns, and each redraw is timed
  from the oldest move it includes.

Prints percentiles and writes ``benchmarks/results/studio.json``. Goal (issue 17): the 95th
percentile of ``settled`` at most 50 ms on the development machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from fuzzyrled.studio.headless import chromium, serve, wait_idle
from fuzzyrled.studio.session import open_session

HERE = Path(__file__).resolve().parent
PAPER = HERE.parent / "rulesets" / "rled_avoidance.yaml"
GOAL_MS = 50.0
PHASES = ("surface", "viewer", "terms", "issues")
PARTS = ("queued", "request", "draw", "frame")  # waiting to be sent, the HTTP request (server
# work, transfer, JSON decoding), drawing everything, waiting for the next animation frame

# Runs in the page: press on Z's right breakpoint, move it `count` times, report latencies.
DRAG = """
const [count, interval, done] = [arguments[0], arguments[1], arguments[arguments.length - 1]];
const studio = window.studio, canvas = document.getElementById('terms-canvas');
const handles = studio.handles().filter((h) => h.termName === 'Z');
const b = handles.find((h) => h.param === 'b'), c = handles.find((h) => h.param === 'c');
const box = canvas.getBoundingClientRect(), perRad = (c.px - b.px) / 0.3;
const at = (x, y, type) => canvas.dispatchEvent(new PointerEvent(type, {
  clientX: box.left + x, clientY: box.top + y, pointerId: 1, bubbles: true, isPrimary: true }));
const settle = () => new Promise((resolve) => {
  const later = () => requestAnimationFrame(() => requestAnimationFrame(resolve));
  const poll = () => (studio.idle() ? later() : setTimeout(poll, 1));
  poll();
});
(async () => {
  at(c.px, c.py, 'pointerdown');
  const first = studio.state.latencies.length, firstPhase = studio.state.phases.length;
  for (let k = 0; k < count; k++) {
    const value = 0.32 + 0.28 * ((k % 14) / 13);          // 0.32 .. 0.60 rad and back
    at(c.px + (value - 0.3) * perRad, c.py, 'pointermove');
    if (interval > 0) await new Promise((r) => setTimeout(r, interval)); else await settle();
  }
  await settle();
  at(c.px, c.py, 'pointerup');
  const phases = studio.state.phases.slice(firstPhase);
  done(studio.state.latencies.slice(first).map((s, k) => ({ ...s, phases: phases[k] })));
})();
"""


def percentiles(values: list[float]) -> dict[str, float]:
    array = np.asarray(values, dtype=float)
    return {
        "n": int(array.size),
        "median_ms": round(float(np.percentile(array, 50)), 2),
        "p95_ms": round(float(np.percentile(array, 95)), 2),
        "max_ms": round(float(array.max()), 2),
    }


def measure(drags: int) -> dict[str, Any]:
    folder = Path(tempfile.mkdtemp(prefix="bench-studio-"))
    shutil.copy(PAPER, folder / PAPER.name)
    session = open_session(str(folder / PAPER.name), folder)
    driver = chromium()
    driver.set_script_timeout(600)
    try:
        with serve(session) as url:
            driver.get(url)
            wait_idle(driver)
            driver.find_element("css selector", "[data-variable='e']").click()
            driver.execute_async_script(DRAG, 10, 0)  # warm-up: JIT of the page, numba's caches
            results = {}
            for name, interval in (("settled", 0), ("continuous", 16)):
                samples = driver.execute_async_script(DRAG, drags, interval)
                phases = np.median([s["phases"] for s in samples], axis=0).round(2).tolist()
                parts = {k: round(float(np.median([s[k] for s in samples])), 2) for k in PARTS}
                results[name] = {
                    **percentiles([s["ms"] for s in samples]),
                    "server_median_ms": round(float(np.median([s["server"] for s in samples])), 2),
                    "parts_median_ms": parts,
                    "draw_median_ms": dict(zip(PHASES, phases, strict=True)),
                }
            grid = driver.execute_script("return window.studio.state.result.surface.n")
    finally:
        driver.quit()
        shutil.rmtree(folder, ignore_errors=True)
    return {"grid": grid, **results}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--drags", type=int, default=100)
    parser.add_argument("--out", type=Path, default=HERE / "results" / "studio.json")
    args = parser.parse_args()
    started = time.perf_counter()
    result = measure(args.drags)
    settled = result["settled"]
    report = {
        "benchmark": "studio drag -> redraw latency, from the browser (headless chromium)",
        "ruleset": "rled_avoidance (drag: e.Z.c between 0.32 and 0.60 rad)",
        "drags": args.drags,
        **result,
        "goal_p95_ms": GOAL_MS,
        "meets_goal": settled["p95_ms"] <= GOAL_MS,
        "python": sys.version.split()[0],
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "wall_s": round(time.perf_counter() - started, 1),
    }
    for name in ("settled", "continuous"):
        r = result[name]
        print(
            f"{name:>10}: median {r['median_ms']:.1f} ms, p95 {r['p95_ms']:.1f} ms, "
            f"max {r['max_ms']:.1f} ms over {r['n']} redraws (server median "
            f"{r['server_median_ms']:.1f} ms; parts {r['parts_median_ms']})"
        )
    print(
        f"goal: p95 of settled <= {GOAL_MS:.0f} ms: {'met' if report['meets_goal'] else 'NOT met'}"
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
