"""``flexsim study``: speed against accuracy studies of a model file.

``flexsim study precision MODEL.toml``  work-precision chart (error against CPU time)
``flexsim study stability MODEL.toml``  where each method fails, and how
``flexsim study modes MODEL.toml --signals S [--tol T]``  the smallest model that converges

Every study but ``band`` (which runs no simulation) takes ``--workers N`` / ``--scheduler ADDRESS``
(its runs as Dask tasks) and ``--resume`` (docs/distributed.md).
``flexsim study band MODEL.toml``       the mode band ``modes = "auto"`` would use
"""

from __future__ import annotations

import argparse
from pathlib import Path


def _common(p: argparse.ArgumentParser, *, sweep: bool) -> None:
    p.add_argument("model", help="model file (.toml)")
    p.add_argument("-o", "--output", help="output directory (default: study-<model> in the current directory)")
    p.add_argument("--signals", nargs="+", help="signals to score (default: the model's [outputs].signals)")
    p.add_argument("--t-end", type=float, help="end time [s] of every run (default: the model's)")
    p.add_argument("--output-step", type=float, help="sample spacing [s] of every run (default: the model's)")
    p.add_argument("--html", action="store_true",
                   help="also write the charts as one interactive, self-contained page (<stem>.html)")
    if sweep:
        p.add_argument("--integrators", nargs="+",
                       help="methods, e.g. gen-alpha rk45-index1:stabilization=none (default: all registered)")
        p.add_argument("--tolerances", nargs="+", type=float, help="tolerances of adaptive methods")
        p.add_argument("--steps", nargs="+", type=float, help="steps [s] of fixed-step methods")
        p.add_argument("--budget", type=float, help="CPU budget [s] per run")
        p.add_argument("--reference", help="reference method (default: the model's integrator if radau-index1 or rk45-index1, else radau-index1)")
        p.add_argument("--reference-tolerance", type=float, help="reference tolerance")
        p.add_argument("--max-reference-error", type=float,
                       help="largest accepted self error of the reference (default 1e-3 of the signal range)")
        p.add_argument("--no-cache", action="store_true", help="do not cache the reference runs")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from cli import _parallel

    sub = parser.add_subparsers(dest="study", metavar="STUDY", required=True)
    p = sub.add_parser("precision", help="error against CPU time for each integrator")
    _common(p, sweep=True)
    _parallel.add_arguments(p)
    p = sub.add_parser("stability", help="map of where each integrator fails, and how")
    _common(p, sweep=True)
    _parallel.add_arguments(p)
    p.add_argument("--drift-tolerance", type=float, help="largest accepted constraint drift [m or rad]")
    p.add_argument("--wrong-threshold", type=float, help="largest accepted relative error [-]")
    p = sub.add_parser("modes", help="smallest model (modes, second-order terms) meeting a tolerance")
    _common(p, sweep=False)
    _parallel.add_arguments(p)
    p.add_argument("--tol", type=float, default=None,
                   help="relative change of the signals [-] counted as converged (default 0.01: 1 %% of each "
                   "signal's range)")
    p.add_argument("--bodies", nargs="+", help="flexible bodies to reduce (default: all)")
    p.add_argument("--patience", type=int, default=1, help="successive quiet additions needed (default 1)")
    p.add_argument("--full-sweep", action="store_true", help="keep adding modes up to the full model")
    p = sub.add_parser("band", help="the mode band modes = \"auto\" would use")
    p.add_argument("model", help="model file (.toml)")
    p.add_argument("--safety", type=float, default=None, help="safety factor (default 3)")


def _out_dir(args) -> Path:
    if args.output:
        return Path(args.output)
    from flexsim.studies.runs import scene_name

    return Path.cwd() / f"study-{scene_name(args.model)}"


def _load(args, out: Path):
    import flexsim
    from flexsim.studies.variants import load_variant, read_model_data, variant_data

    if args.signals:
        return load_variant(args.model, variant_data(read_model_data(args.model), signals=args.signals),
                            out / "variants")
    return flexsim.load(args.model).spec


def _sweep_kwargs(args, out: Path) -> dict:
    from flexsim.studies.runs import available_integrators, scene_name

    kw = {"integrators": args.integrators or available_integrators(), "tolerances": args.tolerances,
          "steps": args.steps, "reference": args.reference, "reference_tolerance": args.reference_tolerance,
          "cache_dir": None if args.no_cache else out / "cache", "t_end": args.t_end,
          "output_step": args.output_step, "name": scene_name(args.model)}
    if args.budget is not None:
        kw["budget"] = args.budget
    if args.max_reference_error is not None:
        kw["max_reference_error"] = args.max_reference_error
    return kw


def _print_paths(paths: dict) -> None:
    for kind, path in paths.items():
        print(f"  {kind}: {path}")


def study_runs(args, out: Path):
    """The :class:`~flexsim.studies.executor.StudyRuns` of ``--workers`` / ``--scheduler`` / ``--resume``.

    Every run is stored in ``<out>/cache/runs`` so that ``--resume`` can continue an
    interrupted study.
    """
    from cli import _parallel
    from flexsim.errors import FlexsimError
    from flexsim.studies.executor import StudyRuns

    return StudyRuns(**_parallel.options(args, FlexsimError), cache_dir=out / "cache" / "runs", resume=args.resume)


def write_outputs(args, kind: str, result, out: Path, writer) -> dict:
    """The files of a study (``writer``: its charts and tables); the one place where a further
    report format (an option of ``args``) adds its files for every study ``kind``."""
    return writer(result, out)


def _print_runs(runs) -> None:
    print(f"  runs: {runs.summary()}")


#: attribute -> option of the study arguments that must be positive finite numbers
_POSITIVE = {"t_end": "--t-end", "output_step": "--output-step", "budget": "--budget",
             "reference_tolerance": "--reference-tolerance", "max_reference_error": "--max-reference-error",
             "drift_tolerance": "--drift-tolerance", "wrong_threshold": "--wrong-threshold", "tol": "--tol"}


def _check_signals(args) -> None:
    import flexsim
    from flexsim.errors import FlexsimError
    from flexsim.model.signals import signal_problem

    spec = flexsim.load(args.model).spec
    for text in args.signals:
        problem = signal_problem(text, spec.bodies, spec.joints, spec.forces)
        if problem is not None:
            raise FlexsimError(f"--signals: bad signal {text!r} of {args.model}: {problem}")


def _check_methods(texts, option: str = "--integrators") -> None:
    from flexsim.errors import FlexsimError
    from flexsim.model.options import option_range_error
    from flexsim.solvers import available, check_options
    from flexsim.studies.runs import parse_method

    known = list(available())
    for text in texts:
        m = parse_method(text)
        if m.integrator not in known:
            raise FlexsimError(f"{option} {text!r}: unknown integrator {m.integrator!r}; "
                               f"available: {', '.join(known)}")
        try:
            opts = check_options(m.integrator, dict(m.options))
        except FlexsimError as exc:
            raise FlexsimError(f"{option} {text!r}: {exc}") from None
        problem = option_range_error(opts)
        if problem is not None:
            raise FlexsimError(f"{option} {text!r}: {problem[1]}")


def check_arguments(args) -> None:
    """Reject option values no study can use before any run, naming the option."""
    import math

    from flexsim.errors import FlexsimError

    def positive(option: str, value) -> None:
        if value is not None and not (math.isfinite(value) and value > 0.0):
            raise FlexsimError(f"{option}: expected a positive finite number, got {value!r}")

    if args.study == "band":
        if args.safety is not None and not (math.isfinite(args.safety) and args.safety >= 1.0):
            raise FlexsimError(f"--safety: expected a safety factor >= 1, got {args.safety!r}")
        return
    for attr, option in _POSITIVE.items():
        positive(option, getattr(args, attr, None))
    for attr, option in (("tolerances", "--tolerances"), ("steps", "--steps")):
        for value in getattr(args, attr, None) or ():
            positive(option, value)
    if getattr(args, "patience", 1) < 1:
        raise FlexsimError(f"--patience: expected at least 1, got {args.patience}")
    if getattr(args, "integrators", None):
        _check_methods(args.integrators)
    if getattr(args, "reference", None):
        _check_methods([args.reference], "--reference")
    from flexsim.results import check_output_path

    # files are written into the directory (never replacing it): only a file there is refused
    check_output_path(_out_dir(args), "study output directory", inputs={args.model: "the model file"},
                      directory=True, replace=False, make_parents=True)
    if getattr(args, "signals", None):
        _check_signals(args)


def run(args) -> int:
    if not getattr(args, "html", False):
        return _run(args)
    from flexsim.studies.output import collecting_charts, machine_info, study_html_path, write_study_html

    with collecting_charts() as charts:
        code = _run(args)
    page = study_html_path(charts)
    if page is not None:
        print(f"  html: {write_study_html(page, f'flexsim study {args.study}: {args.model}', charts, machine_info())}")
    return code


def _run(args) -> int:
    from flexsim.studies.output import fmt_error

    check_arguments(args)
    if args.study == "band":
        return _band(args)
    out = _out_dir(args)
    if args.study == "precision":
        from flexsim.studies.precision import precision_study, write_precision

        with study_runs(args, out) as runs:
            study = precision_study(_load(args, out), **_sweep_kwargs(args, out), runs=runs)
        paths = write_outputs(args, "precision", study, out, write_precision)
        _print_runs(runs)
        print(f"work-precision of {study.model}: {len(study.points)} runs, reference {study.reference} "
              f"(self error {fmt_error(study.reference_floor)})")
        for m in study.methods():
            pts = [p for p in study.points if p.method == m]
            best = min(pts, key=lambda p: p.error)
            print(f"  {m:34s} best error {fmt_error(best.error)} at {best.setting_name} {best.setting:.0e} "
                  f"({best.cpu_time:.3g} s CPU); {sum(p.status != 'ok' for p in pts)} failed")
        _print_paths(paths)
        return 0
    if args.study == "stability":
        from flexsim.studies.stability import stability_study, write_stability

        kw = _sweep_kwargs(args, out)
        if args.drift_tolerance is not None:
            kw["drift_tolerance"] = args.drift_tolerance
        if args.wrong_threshold is not None:
            kw["wrong_threshold"] = args.wrong_threshold
        with study_runs(args, out) as runs:
            smap = stability_study(_load(args, out), **kw, runs=runs)
        paths = write_outputs(args, "stability", smap, out, write_stability)
        _print_runs(runs)
        for r in smap.limits():
            print(f"  {r['model']} {r['method']:34s} loosest ok {r['setting_name']} {r['loosest_ok']:.0e}; "
                  f"failures: {r['failures']}")
        _print_paths(paths)
        return 0
    from flexsim.studies.modes import modes_study, write_modes
    from flexsim.studies.runs import RunSettings

    from flexsim.studies.modes import DEFAULT_TOL, default_signals

    signals = args.signals
    if not signals:
        import flexsim

        signals = default_signals(flexsim.load(args.model).spec)
    with study_runs(args, out) as runs:
        study = modes_study(args.model, signals=signals, tol=DEFAULT_TOL if args.tol is None else args.tol,
                            settings=RunSettings(t_end=args.t_end, output_step=args.output_step),
                            workdir=out / "variants", patience=args.patience, full_sweep=args.full_sweep,
                            bodies=args.bodies, runs=runs)
    paths = write_outputs(args, "modes", study, out, write_modes)
    _print_runs(runs)
    c = study.chosen
    print(f"smallest model meeting tol {study.tol:g}: {c.order.describe()}")
    print(f"  {c.order.size} modes, {c.cpu_time:.3g} s CPU, error against the full model "
          f"{fmt_error(c.error_vs_full)} (full: {study.full.order.size} modes, {study.full.cpu_time:.3g} s CPU)")
    _print_paths(paths)
    return 0


def _band(args) -> int:
    import flexsim
    from flexsim.bands import SAFETY_FACTOR, auto_mode_band, select_modes_in_band
    from flexsim.studies.modes import mode_candidates

    spec = flexsim.load(args.model).spec
    f_max, why = auto_mode_band(spec, SAFETY_FACTOR if args.safety is None else args.safety)
    print(why)
    for body, cands in mode_candidates(spec).items():
        nums, reason = select_modes_in_band([c.frequency for c in cands], f_max)
        print(f"  {body}: keep {', '.join(cands[n - 1].label.split(' ', 1)[1] for n in nums)} -- {reason}")
    return 0
