"""``flexsim run MODEL.toml``: simulate a model file and write its results."""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="model file (.toml)")
    parser.add_argument("-o", "--output", help="results file (default: <model>.results.h5 beside the model)")
    parser.add_argument("--integrator", help="integrator name (overrides [simulation].integrator)")
    parser.add_argument("--t-end", type=float, dest="t_end", help="end time in s (overrides [simulation].t_end)")
    parser.add_argument("--tolerance", type=float, help="error tolerance (overrides [simulation].tolerance)")
    parser.add_argument("--step", type=float, help="(initial) step in s (overrides [simulation].step)")
    parser.add_argument("--max-cpu-time", type=float, dest="max_cpu_time",
                        help="CPU budget in s (overrides [simulation].max_cpu_time)")
    parser.add_argument("--no-plot", action="store_true", help="do not write the PNG of the signals")


class _Bar:
    """A tqdm progress bar over simulated time, shown only on a terminal."""

    def __init__(self, t_end: float):
        from tqdm import tqdm

        self.bar = tqdm(total=t_end, unit="s", unit_scale=False, file=sys.stderr, leave=False,
                        bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]")

    def __call__(self, t: float, *args) -> None:
        t = min(float(t), self.bar.total)
        if t > self.bar.n:
            self.bar.update(t - self.bar.n)

    def close(self) -> None:
        self.bar.close()

    @staticmethod
    def logging():
        """Context in which the console log handlers write through tqdm (above the bar)."""
        from tqdm.contrib.logging import logging_redirect_tqdm

        return logging_redirect_tqdm()


def _fmt(value, fmt: str = "{:.3g}", unit: str = "") -> str:
    try:
        if value is None or value != value or (isinstance(value, int) and value < 0):
            return "n/a"
    except TypeError:
        return str(value)
    return fmt.format(value) + (f" {unit}" if unit else "")


def summary(result, t_end: float) -> str:
    """Lines of the end-of-run summary."""
    s = result.stats
    get = lambda name, default=None: getattr(s, name, default)  # noqa: E731
    steps = get("steps")
    cpu = get("cpu_time")
    per_step = ""
    if isinstance(steps, int) and steps > 0 and cpu == cpu and cpu is not None:
        per_step = f" ({1e3 * cpu / steps:.3g} ms per step)"
    rows = [
        ("status", result.status + (f": {result.message}" if result.message and result.status != "ok" else "")),
        ("integrator", str(get("integrator", "") or "n/a")),
        ("time reached", f"{_fmt(result.t_reached, '{:.6g}')} of {t_end:.6g} s"),
        ("steps", f"{_fmt(steps, '{:d}')} (rejected {_fmt(get('rejected_steps'), '{:d}')}"
                  + (f", {get('events')} force-law switch{'es' if get('events') != 1 else ''} located"
                     if get("events") else "") + ")"),
        ("Newton iterations", _fmt(get("newton_iterations"), "{:d}")),
        ("Jacobians", _fmt(get("jacobian_evaluations"), "{:d}")),
        ("constraint drift", f"position {_fmt(get('max_position_drift'))}, "
                             f"velocity {_fmt(get('max_velocity_drift'))}"),
        ("CPU time", _fmt(cpu, "{:.3g}", "s") + per_step),
        ("results", str(result.results_path)),
    ]
    rows += [("note", n) for n in (get("notes", ()) or ())]
    if result.plot_path is not None:
        rows.append(("plot", str(result.plot_path)))
    return "\n".join(f"{k:<18} {v}" for k, v in rows)


@contextlib.contextmanager
def stop_on_signals():
    """SIGINT and SIGTERM end the run the same way: at its next output sample, a
    :class:`flexsim.stop.StopSignal` (a KeyboardInterrupt naming the signal), so the results
    are kept and closed as interrupted (a second signal, or one outside the run: at once)."""
    from flexsim.stop import stop_at_samples

    with stop_at_samples((signal.SIGINT, signal.SIGTERM)):
        yield


def run(args: argparse.Namespace) -> int:
    import flexsim
    from flexsim.api import RunInterrupted, StopSignal, default_results_path

    model = flexsim.load(args.model)
    overrides = dict(integrator=args.integrator, t_end=args.t_end, tolerance=args.tolerance,
                     step=args.step, max_cpu_time=args.max_cpu_time)
    settings = model.settings(**overrides)
    bar = _Bar(settings.t_end) if sys.stderr.isatty() else None
    worker = None
    if not args.no_plot and model.spec.outputs.plot and model.spec.outputs.signals:
        from cli.plot_worker import PlotWorker

        # imports matplotlib and makes the figure on the other core during the run
        worker = PlotWorker.start(n_axes=len(model.spec.outputs.signals))
    try:
        # log lines (e.g. the compile notice of a first run) above the bar, not glued to it
        with stop_on_signals(), (bar.logging() if bar is not None else contextlib.nullcontext()):
            out = args.output if args.output is not None else default_results_path(model.path)  # never memory
            result = model.run(out, **overrides, progress=bar, plot=False if args.no_plot else None,
                               plotter=worker.plot if worker is not None else None)
    except RunInterrupted as exc:
        if bar is not None:
            bar.close()
        result = exc.result
        print(summary(result, settings.t_end))
        kept = (f"the results up to t = {result.t_reached:.6g} s are in {result.results_path}"
                if result.samples else
                f"no sample was recorded; {result.results_path} holds the model and the status only")
        print(f"flexsim: {args.model}: run {result.message}; {kept} (status 'interrupted')",
              file=sys.stderr)
        return 128 + getattr(signal.Signals, exc.signal_name.split(" ")[0], signal.SIGINT).value
    except StopSignal as exc:  # before the results file was opened, or while plotting after it
        print(f"flexsim: {args.model}: interrupted by {exc.signal_name}", file=sys.stderr)
        return 128 + exc.signum
    finally:
        if bar is not None:
            bar.close()
        if worker is not None:
            worker.close()
    print(summary(result, settings.t_end))
    if not result.ok:
        print(f"flexsim: error: {args.model}: the run failed: {result.message} ({_kept(result)})",
              file=sys.stderr)
        return 1
    return 0


def _kept(result) -> str:
    """Where the data of a run that stopped early are, or that there are none."""
    if result.samples == 0:
        return f"no sample was recorded; {result.results_path} holds the model and the status only"
    return f"results up to t = {result.t_reached:.6g} s kept in {result.results_path}"
