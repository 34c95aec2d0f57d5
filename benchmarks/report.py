"""Size, write time and browser load time of ``flexsim report`` pages (not a timed test).

    .venv/bin/python benchmarks/report.py [--results engine.results.h5] [--t-end 10] [--loads 3]
                                          [--screenshot docs/figures/report-engine.png]

Scenario (issue 20): the engine example (examples/engine: crank, FE piston rod of a ``fembs
reduce`` SID with its surface mesh, piston) run for ``--t-end`` seconds (default 10; without
``--results`` the run is made first, about 130 CPU-s). Reports, as a Markdown table:

- the page's size and how much of it is plotly.js;
- writing the page (wall and CPU seconds of ``write_report``);
- opening it in headless Chromium, offline (``flexsim.report.browser``), as opened and with
  every folded group of figures opened (``#open-all``): the page's own clock from navigation
  start to the first screen drawn and painted (the figures near the top, ``<body
  data-first-ms>``) and to every open figure and the 3D view drawn (``data-load-ms``), the
  wall time of the whole Chromium process (start-up included) and its CPU time (the children's
  rusage), each for the report, for a page with plotly.js alone and for an empty page, so the
  start-up and plotly.js's own cost can be told apart;
- the machine and its load average (the numbers scale with a busy machine);
- where the report's time goes: the page's timeline in real time (``data-marks``: response
  end, plotly.js parsed, content parsed, first paint, first screen drawn, the 3D view's set-up
  and drawing);
- the 3D view's cost per frame: frames drawn as the playback draws them and at rest
  (``flexsimScene.drawFrame``), median milliseconds.

With ``--screenshot PATH`` it also writes the screenshot of docs/report.md and the README.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from flexsim.report import write_report  # noqa: E402
from flexsim.report.browser import find_chromium, load_page, load_page_real_time, screenshot  # noqa: E402
from flexsim.report.page import page, plotly_js, write_page  # noqa: E402
from flexsim.studies.output import machine_info  # noqa: E402


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_engine(directory: Path, t_end: float) -> Path:
    out = directory / "engine.results.h5"
    cmd = [sys.executable, "-m", "cli.flexsim", "run", str(ROOT / "examples" / "engine" / "model.toml"),
           "--t-end", str(t_end), "--no-plot", "-o", str(out)]
    print(f"running the engine for {t_end:g} s ...", file=sys.stderr)
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return out


def measure_loads(html: Path, loads: int, fragment: str = "") -> dict[str, float]:
    page_ms, first_ms, wall, cpu = [], [], [], []
    for _ in range(loads):
        before = children_cpu()
        res = load_page(html, fragment=fragment)
        cpu.append(children_cpu() - before)
        if res.attributes.get("ready") != "1" or res.errors or res.requests:
            raise SystemExit(f"{html}: the page did not load cleanly: {res.attributes} {res.errors} {res.requests}")
        page_ms.append(float(res.attributes.get("load-ms", "nan")))
        first_ms.append(float(res.attributes.get("first-ms", "nan")))
        wall.append(res.wall_time)
    # the timeline from the real-time loads only: under virtual time its points bunch together
    real_first, real_drawn, real_ready, start, real_marks = [], [], [], [], {}
    for _ in range(loads):  # as a user opens it: real time (the loads above: virtual time)
        rt = load_page_real_time(html, fragment=fragment)
        real_first.append(float(rt.attributes.get("first-ms", "nan")) / 1e3)
        real_drawn.append(float(rt.attributes.get("load-ms", "nan")) / 1e3)
        real_ready.append(rt.ready_s)
        start.append(rt.start_s)
        for item in filter(None, rt.attributes.get("marks", "").split(";")):
            name, _, ms = item.rpartition("=")
            real_marks.setdefault(name, []).append(float(ms))
    return {"real_first_s": statistics.median(real_first), "real_drawn_s": statistics.median(real_drawn),
            "real_ready_s": statistics.median(real_ready), "start_s": statistics.median(start),
            "page_s": statistics.median(page_ms) / 1e3, "first_s": statistics.median(first_ms) / 1e3, "wall_s": statistics.median(wall),
            "cpu_s": statistics.median(cpu), "frames": float(res.attributes.get("frames", 0)),
            "plots": float(res.attributes.get("plots", 0)),
            "real_marks": {k: statistics.median(v) / 1e3 for k, v in real_marks.items()}}


#: Draws frames of the 3D view as the playback does (one sample per pixel) and at rest (2 x 2),
#: spread over the run, after the page is ready; the milliseconds of each.
VIEW_PROBE = """(function () {
  var S = window.flexsimScene, out = {moving: [], rest: []};
  if (!S) { return JSON.stringify(out); }
  for (var i = 0; i < 40; i++) { out.moving.push(S.drawFrame(Math.round(i * (S.frames - 1) / 39), true)); }
  for (var i = 0; i < 10; i++) { out.rest.push(S.drawFrame(Math.round(i * (S.frames - 1) / 9), false)); }
  return JSON.stringify(out);
})()"""


def measure_view(html: Path) -> dict[str, float]:
    """Median milliseconds per frame of the 3D view, playing and at rest (real time)."""
    import json

    got = json.loads(load_page_real_time(html, evaluate=VIEW_PROBE).value)
    return {k: statistics.median(v) if v else float("nan") for k, v in got.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--results", type=Path, help="results of the engine run (default: run it now)")
    ap.add_argument("--model", type=Path, help="the model file of --results, if not where it was run "
                    "(default: the model path the results name)")
    ap.add_argument("--t-end", type=float, default=10.0, help="end time [s] of the engine run (default 10)")
    ap.add_argument("--loads", type=int, default=3, help="browser loads per page (median; default 3)")
    ap.add_argument("--screenshot", type=Path, help="also write a screenshot of the engine page here")
    args = ap.parse_args(argv)
    if find_chromium() is None:
        raise SystemExit("no Chromium found (Debian: apt-get install chromium)")
    with tempfile.TemporaryDirectory(prefix="report-bench-") as tmp:
        tmp = Path(tmp)
        results = args.results or run_engine(tmp, args.t_end)
        html = tmp / "engine.html"
        t0, c0 = time.perf_counter(), time.process_time()
        rep = write_report(results, html, model_path=args.model)
        write_wall, write_cpu = time.perf_counter() - t0, time.process_time() - c0
        empty = write_page(tmp / "empty.html", "<!DOCTYPE html>\n<html><body data-ready=\"1\"></body></html>\n")
        # plotly.js run inline, as a page that only parses it (a report runs it after its first paint)
        plotly_only = write_page(tmp / "plotly.html", page("plotly.js only", "<p>nothing</p>", [plotly_js()],
                                                                with_plotly=False))
        rows = []
        for name, path, fragment in (("report", html, ""), ("report, every group opened", html, "open-all"),
                                     ("plotly.js alone", plotly_only, ""), ("empty page", empty, "")):
            m = measure_loads(path, args.loads, fragment)
            rows.append((name, path.stat().st_size / 1e6, m))
        view = measure_view(html)
        if args.screenshot:
            screenshot(html, args.screenshot)
            print(f"screenshot: {args.screenshot}", file=sys.stderr)
    load = os.getloadavg()
    print(f"engine, {args.t_end:g} s simulated, {rep.n_frames} animation frames, {rep.n_plots} plots; "
          f"page {rep.size / 1e6:.1f} MB, of which plotly.js {len(plotly_js()) / 1e6:.1f} MB")
    print(f"machine: {machine_info()}; load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
    print(f"write_report: {write_wall:.2f} s wall, {write_cpu:.2f} s CPU\n")
    print("Real time (DevTools protocol, no virtual time: as a user opens the page): the page's clock "
          "from navigation start; browser start-up before it.\n")
    print("| page | size [MB] | browser start [s] | first screen [s] | all drawn [s] | ready, seen outside [s] |")
    print("|---|---|---|---|---|---|")
    for name, size, m in rows:
        print(f"| {name} | {size:.2f} | {m['start_s']:.2f} | {m['real_first_s']:.2f} | {m['real_drawn_s']:.2f} "
              f"| {m['real_ready_s']:.2f} |")
    print("\nVirtual time (``--virtual-time-budget``: the clock runs ahead whenever the page is idle) "
          "and the whole Chromium process:\n")
    print("| page | size [MB] | first screen, page clock [s] | all drawn, page clock [s] | Chromium wall [s] "
          "| Chromium CPU [s] |")
    print("|---|---|---|---|---|---|")

    def sec(x: float) -> str:
        return "-" if x != x else f"{x:.2f}"

    for name, size, m in rows:
        print(f"| {name} | {size:.2f} | {sec(m['first_s'])} | {sec(m['page_s'])} | {m['wall_s']:.2f} | {m['cpu_s']:.2f} |")
    report = rows[0][2]["real_marks"]
    if report:
        print("\nwhere the report's time goes (real time, page clock from navigation start, median of the loads):\n")
        print("| point | page clock [s] |\n|---|---|")
        for name, s in sorted(report.items(), key=lambda kv: kv[1]):
            print(f"| {name} | {s:.2f} |")
    print(f"\n3D view, one frame drawn (median, real time): {view['moving']:.1f} ms while playing or dragging "
          f"(1 sample per pixel), {view['rest']:.1f} ms at rest (2 x 2 samples per pixel)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
