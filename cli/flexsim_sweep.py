"""``flexsim sweep MODEL --set KEY=V1,V2,... [--set ...] [--zip]``: a model over a grid of values.

Each point runs as a task (``--workers N`` / ``--scheduler ADDRESS``); one results file per
point, a summary (CSV, Markdown) and a chart per signal in the output directory
(docs/distributed.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cli import _parallel

    p.add_argument("model", help="model file (.toml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2,...", dest="sets",
                   help="a dotted model-file key and its values, e.g. bodies.rod.damping=0.01,0.02 (repeatable; "
                   "values as in the model file: 1e-3, true, \"name\", [1, 2])")
    p.add_argument("--zip", action="store_true",
                   help="take the i-th value of every --set together (default: every combination)")
    p.add_argument("-o", "--output", help="output directory (default: sweep-<model> in the current directory)")
    p.add_argument("--signals", nargs="+", help="signals to record and summarise (default: the model's)")
    _parallel.add_arguments(p)


def run(args) -> int:
    from cli import _parallel
    from flexsim.errors import FlexsimError
    from flexsim.results import check_output_path
    from flexsim.studies.executor import StudyRuns
    from flexsim.studies.runs import scene_name
    from flexsim.studies.sweep import parse_set, run_sweep, sweep_points, write_sweep

    sets = [parse_set(s) for s in args.sets]
    sweep_points(sets, args.zip)  # key given twice, --zip lengths: refused before loading anything
    out = Path(args.output) if args.output else Path.cwd() / f"sweep-{scene_name(args.model)}"
    check_output_path(out, "sweep output directory", inputs={args.model: "the model file"},
                      directory=True, replace=False, make_parents=True)
    with StudyRuns(**_parallel.options(args, FlexsimError), resume=args.resume, cache_dir=out) as runs:
        sweep = run_sweep(args.model, sets, out, zipped=args.zip, signals=args.signals, runs=runs)
    paths = write_sweep(sweep, out)
    print(f"sweep of {sweep.model}: {len(sweep.points)} points over {', '.join(sweep.keys)}; {sweep.summary()}")
    for p in sweep.points:
        if not p.ok:
            print(f"  point {p.index} ({', '.join(f'{k}={v}' for k, v in p.values.items())}) failed: {p.message}")
    for kind, path in paths.items():
        print(f"  {kind}: {path}")
    return 1 if any(not p.ok for p in sweep.points) else 0
