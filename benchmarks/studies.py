"""Full-size speed/accuracy studies of the shipped scenes, charts and tables into ``docs/figures/studies``.

    .venv/bin/python benchmarks/studies.py                       # every scene, every study
    .venv/bin/python benchmarks/studies.py --scenes slider_crank --studies precision --t-end 5

For each ``examples/<scene>/model.toml``: the work-precision chart (every
integrator over tolerances 1e-3 .. 1e-7 or steps 8h .. h/2), the stability map
(tolerances 1e-2 .. 1e-8, steps 16h .. h/2, a CPU budget per run) and the
model-order search on the scene's physical signals (joint, node and force
signals; modal coordinates are left out since they change meaning with the
mode set). References are cached in ``<out>/cache`` so a re-run only pays for
the sweeps. The machine is written on every chart and table.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: Scenario length of the sweeps: each model file's ``[outputs] study_t_end`` (the studies' own
#: default; none: the scene's t_end), long enough to show the scene's physics -- one crank turn,
#: the rotor run-up, the engine's start, the whole buckling ramp.
#: Scene order (cheapest first).
ORDER = ["slider_crank", "helicopter_rotor", "beam_buckling", "engine"]
INTEGRATORS = ["gen-alpha", "gen-alpha-fixed", "rk45-index1", "radau-index1", "bdf-index1", "ida"]
STABILITY_METHODS = INTEGRATORS + ["rk45-index1:stabilization=none", "rk45-index1:stabilization=baumgarte"]


def physical_signals(spec, name: str = "") -> list[str]:
    """The scored signals that keep their meaning when the mode set changes (no modal coordinates)."""
    return [t for t in scored_signals(spec, name) if ".q." not in t and not t.endswith(".q")]


#: Scenes whose weakly excited modal amplitudes do not converge in max-norm even between gen-alpha
#: at 1e-7 and 1e-8 (their phase drifts: engine q.1-3 differ by 27-79 %, buckling q.2-3 by 0.5-1 %
#: of their ranges): the sweeps score the main signals only.
SCORED = {"engine": ["joints.crank.position", "joints.crank.velocity", "joints.cylinder.position"],
          "beam_buckling": ["bodies.column.q.1", "joints.guide.position"]}


def scored_signals(spec, name: str = "") -> list[str]:
    """Signals scored by the sweeps: all but force-element outputs, which are prescribed (thrust) or jump
    at every velocity reversal (friction), where a max-norm error measures the timing of the jump."""
    if name in SCORED:
        return list(SCORED[name])
    return [s.text for s in spec.outputs.signals if not s.text.startswith("forces.")]


def update_docs(out: Path, docs: Path = ROOT / "docs") -> None:
    """Paste the generated tables and charts into ``docs/study-<study>.md`` between the result markers."""
    import os

    for study in ("precision", "stability", "modes"):
        page = docs / f"study-{study}.md"
        if not page.is_file():
            continue
        begin, end = f"<!-- {study}-results:begin -->", f"<!-- {study}-results:end -->"
        text = page.read_text()
        if begin not in text or end not in text:
            continue
        parts = []
        tables = sorted(out.glob(f"{study}-*.md"), key=lambda p: (p.stem.endswith("-all"), p.stem))
        for md in tables:
            scene = md.stem.split("-", 1)[1]
            rel = os.path.relpath(md.with_suffix(".png"), docs)
            parts.append(f"### {scene}\n\n![{study} {scene}]({rel})\n\n{md.read_text().strip()}\n")
        body = "\n".join(parts) or "(not generated yet: run benchmarks/studies.py)\n"
        head, rest = text.split(begin, 1)
        page.write_text(head + begin + "\n" + body + end + rest.split(end, 1)[1])


def main(argv=None) -> int:
    import flexsim
    from flexsim.errors import FlexsimError
    from flexsim.studies.executor import StudyRuns
    from flexsim.studies.modes import modes_study, write_modes
    from flexsim.studies.precision import precision_study, write_precision
    from flexsim.studies.runs import RunSettings, scene_name
    from flexsim.studies.stability import stability_study, write_stability

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", help="scene directories under examples/ (default: all with a model.toml)")
    ap.add_argument("--studies", nargs="+", default=["precision", "stability", "modes"])
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures" / "studies"))
    ap.add_argument("--t-end", type=float, help="shorter scenario [s] (default: the scene's)")
    ap.add_argument("--budget", type=float, default=20.0, help="CPU budget [s] per run")
    ap.add_argument("--reference-budget", type=float, default=1200.0,
                    help="CPU budget [s] of each reference run (the study's default with its 120 s runs)")
    ap.add_argument("--tol", type=float, default=1e-2, help="model-order tolerance")
    ap.add_argument("--quick", action="store_true",
                    help="fewer settings: tolerances 1e-3 .. 1e-6, stability 1e-2, 1e-4, 1e-6 (steps 8h, 2h, h/2)")
    ap.add_argument("--merge", action="store_true", help="chart every stability-*.csv in --out together")
    ap.add_argument("--update-docs", action="store_true",
                    help="paste the tables and charts into docs/study-*.md (with --out under docs/)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    out = Path(args.out)
    models = sorted((ROOT / "examples").glob("*/model.toml"),
                    key=lambda p: ORDER.index(p.parent.name) if p.parent.name in ORDER else len(ORDER))
    if args.scenes:
        models = [m for m in models if m.parent.name in args.scenes]
    smap = None
    for path in models:
        name = scene_name(path)
        spec = flexsim.load(path).spec
        t_end = args.t_end if args.t_end is not None else spec.outputs.study_t_end
        t0 = time.time()
        common = dict(budget=args.budget, cache_dir=out / "cache", t_end=t_end, name=name, signals=scored_signals(spec, name))
        prec_tols = [1e-3, 1e-4, 1e-5, 1e-6] if args.quick else None
        stab_tols = [1e-2, 1e-4, 1e-6] if args.quick else [1e-2, 1e-4, 1e-6, 1e-8]
        h = spec.simulation.step
        stab_steps = [8 * h, 2 * h, h / 2] if args.quick else None
        try:
            if "precision" in args.studies:
                # the work-precision charts score every signal of the model file, as
                # `flexsim study precision` does by default (the reference is radau-index1 at
                # 1e-10: a friction force that reverses and the modal amplitudes converge)
                # (every run is kept in <out>/cache/runs: a re-run redraws the charts from them)
                with StudyRuns(cache_dir=out / "cache" / "runs", resume=True) as runs:
                    st = precision_study(spec, integrators=INTEGRATORS, tolerances=prec_tols,
                                         reference_budget=args.reference_budget, runs=runs,
                                         **{**common, "signals": None})
                print(name, "precision:", write_precision(st, out)["png"], f"{time.time() - t0:.0f} s wall", flush=True)
            if "stability" in args.studies:
                m = stability_study(spec, integrators=STABILITY_METHODS, tolerances=stab_tols, steps=stab_steps,
                                    **common)
                write_stability(m, out)
                smap = m if smap is None else smap.merged(m)
                print(name, "stability done", f"{time.time() - t0:.0f} s wall", flush=True)
            if "modes" in args.studies:
                sig = physical_signals(spec, name)
                if sig and any(b.type in ("modal", "beam") for b in spec.bodies.values()):
                    st = modes_study(path, signals=sig, tol=args.tol, settings=RunSettings(
                        t_end=t_end, max_cpu_time=args.budget), workdir=out / "variants", full_sweep=True)
                    print(name, "modes:", st.chosen.order.describe(), write_modes(st, out)["png"],
                          f"{time.time() - t0:.0f} s wall", flush=True)
        except FlexsimError as exc:
            print(f"{name}: study failed: {exc}", flush=True)
    if args.merge:
        from flexsim.studies.stability import read_stability_csv

        parts = sorted(p for p in out.glob("stability-*.csv") if p.stem != "stability-all")
        if parts:
            write_stability(read_stability_csv(parts), out, stem="stability-all")
    elif smap is not None and len(models) > 1:
        write_stability(smap, out, stem="stability-all")
    if args.update_docs:
        update_docs(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
