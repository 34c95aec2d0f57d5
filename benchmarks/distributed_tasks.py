"""Studies and sweeps on 1 and 2 Dask workers: speed-up, CPU per task, scheduler overhead.

    .venv/bin/python benchmarks/distributed_tasks.py                 # full: ~10 min on 2 cores
    .venv/bin/python benchmarks/distributed_tasks.py --quick         # smoke run, ~2 min

Measures, on this machine:

1. the scheduler's overhead per task: 400 no-op tasks through a LocalCluster of 2 workers
   (wall per task), and the round trip of one task (submit -> result, median of 30);
2. the kernel warm-up per worker (CPU of the worker plugin) against a task's CPU;
3. a 16-point sweep of ``examples/slider_crank`` (4 drive speeds x 4 friction coefficients,
   each point the model file's 10 s, or ``--sweep-t-end``) with 1 and 2 workers;
4. the four-scene stability map (every shipped scene, 3 adaptive methods x 3 tolerances)
   with 1 and 2 workers, the four scenes' studies run together (``StudyRuns.together``: one
   pool of 36 tasks); the references are computed and cached first (they are 2 runs per
   scene in this process, the same for both), so the timed part is the map's runs.

3 and 4 run as ``--repeat`` pairs (1 worker, then 2, back to back) and report the median
of the wall ratios and, from the tasks' own clocks, the CPU per task, the sum of the tasks'
CPU over wall x workers (efficiency: 1 when both workers did nothing but the tasks) and how
busy the workers were (task wall time over span x workers: below 1 when a worker waited).
Every figure is written to ``docs/figures/distributed.json`` with the machine and the load
average before and after (the machine is shared: the CPU sums say how much work was done
whatever the wall clock shows).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCENES = {"slider_crank": 2.0, "helicopter_rotor": 1.0, "beam_buckling": 2.0, "engine": 0.1}
SCORED = {"slider_crank": ["joints.slide.position"], "helicopter_rotor": ["joints.flap.position"],
          "beam_buckling": ["joints.guide.position"], "engine": ["joints.cylinder.position"]}
METHODS = ["gen-alpha", "rk45-index1", "bdf-index1"]
TOLS = (1e-3, 1e-4, 1e-5)


def noop(x):
    return x


def overhead(n_tasks: int = 400) -> dict:
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as cluster, Client(cluster) as c:
        c.submit(noop, 0).result()
        t0 = time.perf_counter()
        c.gather(c.map(noop, range(n_tasks), pure=False))
        per_task = (time.perf_counter() - t0) / n_tasks
        trips = []
        for i in range(30):
            t = time.perf_counter()
            c.submit(noop, i, pure=False).result()
            trips.append(time.perf_counter() - t)
    return {"tasks": n_tasks, "wall_per_task_s": per_task, "round_trip_median_s": statistics.median(trips)}


def data_sizes() -> dict:
    """Bytes that travel per task: a study run's input and outcome, a sweep point's input and summary."""
    import pickle

    import cloudpickle

    from flexsim.studies.executor import FileRun
    from flexsim.studies.runs import RunSettings, simulator_runner
    from flexsim.studies.sweep import PointTask
    from flexsim.studies.variants import load_variant, read_model_data, variant_data

    path = ROOT / "examples" / "slider_crank" / "model.toml"
    spec = load_variant(path, variant_data(read_model_data(path), signals=SCORED["slider_crank"]),
                        Path(tempfile.mkdtemp()))
    settings = RunSettings(integrator="gen-alpha", tolerance=1e-4, t_end=1.0)
    out = simulator_runner(spec, settings)
    task = PointTask(0, str(path), {"forces.fric.coefficient": 0.1}, ("joints.slide.position",), "/x/p.h5", "/x/p.json")
    summary = {"index": 0, "changes": {"forces.fric.coefficient": 0.1}, "status": "ok", "message": "x" * 60,
               "figures": {"joints.slide.position": {"final": 0.0, "max": 0.0, "min": 0.0, "rms": 0.0}},
               "results": "/x/p.h5"}
    return {"study_task_in_bytes": len(cloudpickle.dumps(FileRun(str(spec.path), settings))),
            "study_task_out_bytes": len(pickle.dumps(out)), "study_task_samples": int(out.time.size),
            "sweep_task_in_bytes": len(cloudpickle.dumps(task)), "sweep_task_out_bytes": len(pickle.dumps(summary))}


def _timed(fn):
    l0, w0 = os.getloadavg()[0], time.perf_counter()
    out = fn()
    return out, time.perf_counter() - w0, l0, os.getloadavg()[0]


def _task_figures(runs, wall: float, workers: int) -> dict:
    """CPU per task and how busy the workers were, from the tasks' own clocks (batch_tasks.occupancy)."""
    from batch_tasks import occupancy

    tasks = runs.tasks
    cpu = [t.cpu_time for t in tasks]
    occ = occupancy(tasks, workers)
    per_worker: dict[str, float] = {}
    for t in tasks:
        per_worker[t.worker] = per_worker.get(t.worker, 0.0) + t.cpu_time
    return {"tasks": len(tasks), "task_cpu_sum_s": sum(cpu), "task_cpu_median_s": statistics.median(cpu),
            "task_cpu_max_s": max(cpu), "task_wall_sum_s": sum(t.wall_time for t in tasks),
            "workers_busy": occ["busy"], "task_cpu_share": occ["cpu_share"],
            # the work done per second of wall against what the workers could do: 1 = perfect
            "efficiency": sum(cpu) / (wall * workers), "cpu_speedup": sum(cpu) / wall,
            # the speed-up if every worker had a core to itself: all the CPU over the busiest worker's
            # CPU, divided by how busy the workers were (idle gaps between tasks count against it)
            "worker_cpu_s": sorted(per_worker.values()),
            "core_each_speedup": sum(cpu) / max(per_worker.values()) * occ["busy"]}


def sweep_bench(workers: int, out: Path, t_end: float | None) -> dict:
    from flexsim.studies.executor import StudyRuns
    from flexsim.studies.sweep import run_sweep

    model = ROOT / "examples" / "slider_crank" / "model.toml"
    sets = [("joints.drive.drive.speed", [0.6, 0.9, 1.2566370614359172, 1.6]),
            ("forces.fric.coefficient", [0.025, 0.05, 0.1, 0.2])]
    if t_end is not None:
        sets.append(("simulation.t_end", [t_end]))
    with StudyRuns(workers=workers, progress=False) as runs:
        if not runs.parallel.in_process:
            runs.pool.client  # noqa: B018 (start the cluster outside the timed part)
        sw, wall, l0, l1 = _timed(lambda: run_sweep(model, sets, out / f"sweep-{workers}-{time.time_ns()}",
                                                    signals=["joints.slide.position"], runs=runs))
        warm = _warm_up_cpu(runs)
        figs = _task_figures(runs, wall, workers)
    return {"workers": workers, "points": len(sw.points), "failed": sw.counts["failed"], "wall_s": wall,
            **figs, "load_before": l0, "load_after": l1, "warm_up_cpu_s": warm}


def _warm_up_cpu(runs) -> list[float]:
    client = runs.pool.client
    if client is None:
        return []
    got = client.run(lambda dask_worker: getattr(dask_worker, "warm_up_cpu_time", float("nan")))
    return sorted(got.values())


def _scene_specs(cache: Path, quick: bool) -> dict:
    from flexsim.studies.stability import stability_study
    from flexsim.studies.variants import load_variant, read_model_data, variant_data

    scenes = list(SCENES)[:2] if quick else list(SCENES)
    specs = {}
    for s in scenes:
        path = ROOT / "examples" / s / "model.toml"
        specs[s] = load_variant(path, variant_data(read_model_data(path), signals=SCORED[s]), cache / "variants")
    for s in scenes:  # references into the cache, outside the timed part
        stability_study(specs[s], **_map_kwargs(cache), t_end=SCENES[s], integrators=[], name=s)
    return specs


def _map_kwargs(cache: Path) -> dict:
    return dict(tolerances=TOLS, steps=[], reference="gen-alpha", reference_tolerance=1e-8,
                max_reference_error=0.5, budget=60.0, cache_dir=cache / "refs")


def stability_bench(workers: int, cache: Path, specs: dict) -> dict:
    """The map over the scenes: every scene a study, all run together (one pool of tasks)."""
    from flexsim.studies.executor import StudyRuns
    from flexsim.studies.stability import stability_study

    kw = _map_kwargs(cache)

    def study(s):
        return lambda runs: stability_study(specs[s], **kw, integrators=METHODS, t_end=SCENES[s], runs=runs, name=s)

    with StudyRuns(workers=workers, progress=False) as runs:
        if not runs.parallel.in_process:
            runs.pool.client  # noqa: B018
        maps, wall, l0, l1 = _timed(lambda: runs.together([study(s) for s in specs]))
        figs = _task_figures(runs, wall, workers)
    cells = [c for m in maps for c in m.cells]
    return {"workers": workers, "scenes": list(specs), "runs": len(cells), "wall_s": wall,
            "run_cpu_sum_s": sum(c.cpu_time for c in cells), "run_cpu_max_s": max(c.cpu_time for c in cells),
            **figs, "load_before": l0, "load_after": l1, "verdicts": [c.verdict for c in cells]}


def _pairs(name: str, bench, repeat: int) -> dict:
    """1 and 2 workers back to back, ``repeat`` times; the medians of the ratios."""
    rows = []
    for _ in range(repeat):
        pair = [bench(1), bench(2)]
        rows.extend(pair)
        one, two = pair
        print(f"{name}: wall {one['wall_s']:.1f} s -> {two['wall_s']:.1f} s ({one['wall_s'] / two['wall_s']:.2f}); "
              f"efficiency {one['efficiency']:.2f} / {two['efficiency']:.2f}, workers busy {two['workers_busy']:.2f}, "
              f"task CPU median {two['task_cpu_median_s']:.3g} s, per worker {two['worker_cpu_s']} s "
              f"(speed-up with a core each {two['core_each_speedup']:.2f}); "
              f"load {one['load_before']:.1f}-{two['load_after']:.1f}",
              flush=True)
    ones, twos = rows[0::2], rows[1::2]
    return {"runs": rows,
            "wall_speedup_median": statistics.median(a["wall_s"] / b["wall_s"] for a, b in zip(ones, twos)),
            "cpu_speedup_median": statistics.median(b["cpu_speedup"] for b in twos),
            "efficiency_median": statistics.median(b["efficiency"] for b in twos),
            "workers_busy_median": statistics.median(b["workers_busy"] for b in twos),
            "core_each_speedup_median": statistics.median(b["core_each_speedup"] for b in twos)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two scenes, short sweep runs")
    ap.add_argument("--repeat", type=int, default=3, help="1-vs-2 worker pairs per benchmark (default 3)")
    ap.add_argument("--only", choices=["sweep", "stability"], help="one of the two benchmarks")
    ap.add_argument("--sweep-t-end", type=float, default=None,
                    help="end time [s] of each sweep point (default: the model file's, 10 s; the "
                         "figures before were made with 2 s, 0.4 CPU-s a point)")
    ap.add_argument("-o", "--output", default=str(ROOT / "docs" / "figures" / "distributed.json"))
    args = ap.parse_args(argv)
    from flexsim.studies.output import machine_info

    work = Path(tempfile.mkdtemp(prefix="flexsim-dist-bench-"))
    res = {"machine": machine_info(), "cores": os.cpu_count(), "quick": args.quick, "repeat": args.repeat,
           "sweep_t_end": args.sweep_t_end}
    res["overhead"] = overhead(100 if args.quick else 400)
    print("overhead", res["overhead"], flush=True)
    res["data"] = data_sizes()
    print("data", res["data"], flush=True)
    t_end = 0.5 if args.quick else args.sweep_t_end
    if args.only in (None, "sweep"):
        res["sweep"] = _pairs("sweep", lambda w: sweep_bench(w, work, t_end), args.repeat)
    if args.only in (None, "stability"):
        specs = _scene_specs(work / "stab", args.quick)
        res["stability"] = _pairs("stability map", lambda w: stability_bench(w, work / "stab", specs), args.repeat)
        verdicts = {tuple(r["verdicts"]) for r in res["stability"]["runs"]}
        assert len(verdicts) == 1, "verdicts differ between runs"
    for k in ("sweep", "stability"):
        if k in res:
            r = res[k]
            print(f"{k}: median of {args.repeat} pairs: wall speed-up {r['wall_speedup_median']:.2f}, "
                  f"task CPU / wall with 2 workers {r['cpu_speedup_median']:.2f} (efficiency "
                  f"{r['efficiency_median']:.2f}), workers busy {r['workers_busy_median']:.2f}, "
                  f"speed-up with a core per worker {r['core_each_speedup_median']:.2f}")
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
