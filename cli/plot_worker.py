"""The PNG of ``flexsim run`` drawn by a second process that imports matplotlib meanwhile.

Importing matplotlib costs about 0.5 CPU-s, as much as half the integration of the slider
crank. ``flexsim run`` therefore starts this worker before the run when it will plot:
the worker imports matplotlib and :mod:`flexsim.plot` on the other core while the model
integrates and makes the empty figure of the run's signals (``--axes N``, ~0.1 s of a
six-signal plot), then waits for one JSON line ``{"results": PATH}`` on stdin, draws with
:func:`flexsim.plot.plot_signals` into that figure (the same function, hence the same PNG,
written atomically) and answers one line, ``{"ok": PNG}`` or ``{"error": MESSAGE}`` (a
:class:`~flexsim.errors.FlexsimError`'s text, raised again by the caller). End of input
without a request ends it without drawing; the caller kills a worker it will not need
(the run failed early or was interrupted).

If the worker cannot start or dies, the caller draws in its own process as before.
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from pathlib import Path

log = logging.getLogger(__name__)


class PlotWorker:
    """The caller's side: :meth:`start` before the run, :meth:`plot` after it, :meth:`close`."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc

    @classmethod
    def start(cls, n_axes: int | None = None) -> PlotWorker | None:
        """The worker, or None if it cannot start; ``n_axes``: the signals the plot will have
        (the worker makes that figure meanwhile; any other count works too, only slower)."""
        from flexsim.mbs.precompile import child_env

        argv = [] if not n_axes else ["--axes", str(int(n_axes))]
        try:
            proc = subprocess.Popen([sys.executable, "-m", "cli.plot_worker", *argv], env=child_env(),
                                    stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
        except OSError as exc:
            log.debug("no plot worker (%s)", exc)
            return None
        from flexsim.machine import count_as_own

        count_as_own(proc.pid)  # its import is this run's work: the compile helper may still start
        return cls(proc)

    def plot(self, results: Path) -> Path:
        """The PNG of ``results`` (path of the PNG written); drawn here if the worker fails.

        Raises
        ------
        FlexsimError
            What :func:`flexsim.plot.plot_signals` raised in the worker.
        """
        from flexsim.errors import FlexsimError
        from flexsim.machine import forget_own

        try:
            out, err = self.proc.communicate(json.dumps({"results": str(results)}) + "\n")
            answer = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
        except (OSError, ValueError) as exc:
            answer, err = {}, str(exc)
        finally:
            forget_own(self.proc.pid)
        if "ok" in answer:
            return Path(answer["ok"])
        if "error" in answer:
            raise FlexsimError(answer["error"])
        log.debug("plot worker failed (%s): %s", self.proc.returncode, (err or "")[-2000:])
        from flexsim.plot import plot_signals

        return plot_signals(results)

    def close(self) -> None:
        """End the worker if it still runs: no request will come (the run failed early or
        was interrupted), so its import is of no use; killed, not waited for."""
        from flexsim.machine import forget_own

        forget_own(self.proc.pid)
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        for pipe in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
            if pipe is not None:
                pipe.close()


def main(argv: list[str] | None = None) -> int:
    """The worker's side (``python -m cli.plot_worker [--axes N]``)."""
    import signal

    # Ctrl-C reaches the whole process group: the caller decides (it ends the worker)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    args = sys.argv[1:] if argv is None else list(argv)
    if args and not (len(args) == 2 and args[0] == "--axes" and args[1].isdigit()):
        raise SystemExit(f"cli.plot_worker: expected no arguments or --axes N, got {args}")
    n_axes = int(args[1]) if args else 0
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401  (the point: import now)
    from matplotlib.figure import Figure  # noqa: F401

    from flexsim.errors import FlexsimError
    from flexsim.plot import new_figure, plot_signals

    prepared = new_figure(n_axes) if n_axes > 0 else None  # the figure too, while the run goes

    line = sys.stdin.readline()
    if not line.strip():
        return 0
    try:
        answer = {"ok": str(plot_signals(json.loads(line)["results"], figure=prepared))}
    except FlexsimError as exc:
        answer = {"error": str(exc)}
    print(json.dumps(answer), flush=True)
    return 0


if __name__ == "__main__":
    from fembs_py.process_exit import last_job

    sys.exit(last_job(main))  # the caller waits for this process's end
