"""Studies and sweeps on 1 and 2 Dask workers: speed-up, CPU per task, scheduler overhead.

    .venv/bin/python benchmarks/distributed.py                 # full: ~10 min on 2 cores
    .venv/bin/python benchmarks/distributed.py --quick         # smoke run, ~2 min

Measures, on this machine:

1. the scheduler's overhead per task: 400 no-op tasks through a LocalCluster of 2 workers
   (wall per task), and the round trip of one task (submit -> result, median of 30);
2. the kernel warm-up per worker (CPU of the worker plugin) against a task's CPU;
3. a 16-point sweep of ``examples/slider_crank`` (4 drive speeds x 4 friction coefficients)
   with 1 and 2 workers;
4. the four-scene stability map (every shipped scene, 3 adaptive methods x 3 tolerances)
   with 1 and 2 workers; the references are computed and cached first (they are 2 runs
   per scene in this process, the same for both), so the timed part is the map's runs.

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
# This file's name is the name of Dask's package: keep its folder off the path (here and in the
# worker processes, which inherit sys.path) so that "import distributed" finds Dask.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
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


def sweep_bench(workers: int, out: Path, t_end: float) -> dict:
    from flexsim.studies.executor import StudyRuns
    from flexsim.studies.sweep import run_sweep

    model = ROOT / "examples" / "slider_crank" / "model.toml"
    sets = [("joints.drive.drive.speed", [0.6, 0.9, 1.2566370614359172, 1.6]),
            ("forces.fric.coefficient", [0.025, 0.05, 0.1, 0.2]), ("simulation.t_end", [t_end])]
    with StudyRuns(workers=workers, progress=False) as runs:
        if not runs.parallel.in_process:
            runs.pool.client  # noqa: B018 (start the cluster outside the timed part)
        sw, wall, l0, l1 = _timed(lambda: run_sweep(model, sets, out / f"sweep-{workers}",
                                                    signals=["joints.slide.position"], runs=runs))
        warm = _warm_up_cpu(runs)
    cpu = [p.cpu_time for p in sw.points]
    return {"workers": workers, "points": len(sw.points), "failed": sw.counts["failed"], "wall_s": wall,
            "task_cpu_sum_s": sum(cpu), "task_cpu_max_s": max(cpu), "task_cpu_median_s": statistics.median(cpu), "load_before": l0,
            "load_after": l1, "warm_up_cpu_s": warm}


def _warm_up_cpu(runs) -> list[float]:
    client = runs.pool.client
    if client is None:
        return []
    got = client.run(lambda dask_worker: getattr(dask_worker, "warm_up_cpu_time", float("nan")))
    return sorted(got.values())


def stability_bench(workers: int, cache: Path, quick: bool) -> dict:
    from flexsim.studies.executor import StudyRuns
    from flexsim.studies.stability import stability_study
    from flexsim.studies.variants import load_variant, read_model_data, variant_data

    scenes = list(SCENES)[:2] if quick else list(SCENES)
    specs = {}
    for s in scenes:
        path = ROOT / "examples" / s / "model.toml"
        specs[s] = load_variant(path, variant_data(read_model_data(path), signals=SCORED[s]), cache / "variants")
    kw = dict(tolerances=TOLS, steps=[], reference="gen-alpha", reference_tolerance=1e-8,
              max_reference_error=0.5, budget=60.0, cache_dir=cache / "refs")
    for s in scenes:  # references into the cache, outside the timed part
        stability_study(specs[s], **kw, t_end=SCENES[s], integrators=[], name=s)
    cells = []
    with StudyRuns(workers=workers, progress=False) as runs:
        if not runs.parallel.in_process:
            runs.pool.client  # noqa: B018

        def all_scenes():
            for s in scenes:
                cells.extend(stability_study(specs[s], **kw, integrators=METHODS, t_end=SCENES[s], runs=runs,
                                             name=s).cells)

        _, wall, l0, l1 = _timed(all_scenes)
    return {"workers": workers, "scenes": scenes, "runs": len(cells), "wall_s": wall,
            "run_cpu_sum_s": sum(c.cpu_time for c in cells), "run_cpu_max_s": max(c.cpu_time for c in cells),
            "load_before": l0, "load_after": l1,
            "verdicts": [c.verdict for c in cells]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two scenes, short sweep runs")
    ap.add_argument("-o", "--output", default=str(ROOT / "docs" / "figures" / "distributed.json"))
    args = ap.parse_args(argv)
    from flexsim.studies.output import machine_info

    work = Path(tempfile.mkdtemp(prefix="flexsim-dist-bench-"))
    res = {"machine": machine_info(), "cores": os.cpu_count(), "quick": args.quick}
    res["overhead"] = overhead(100 if args.quick else 400)
    print("overhead", res["overhead"], flush=True)
    res["data"] = data_sizes()
    print("data", res["data"], flush=True)
    t_end = 0.5 if args.quick else 2.0
    res["sweep"] = [sweep_bench(w, work, t_end) for w in (1, 2)]
    print("sweep", res["sweep"], flush=True)
    res["stability"] = [stability_bench(w, work / "stab", args.quick) for w in (1, 2)]
    assert res["stability"][0]["verdicts"] == res["stability"][1]["verdicts"], "verdicts differ between 1 and 2 workers"
    for k in ("sweep", "stability"):
        res[f"{k}_speedup"] = res[k][0]["wall_s"] / res[k][1]["wall_s"]
    print("stability", [{k: v for k, v in r.items() if k != "verdicts"} for r in res["stability"]])
    print(f"speed-up with 2 workers: sweep {res['sweep_speedup']:.2f}, stability map {res['stability_speedup']:.2f}")
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
