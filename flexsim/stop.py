"""Ending a run on SIGINT/SIGTERM at an output sample, with the results up to it kept.

A signal handler only records the request (:func:`request_stop`); the run loop
(:func:`flexsim.simulate.simulate`) calls :func:`check_stop` after every output sample it has
handed on, and there raises :class:`StopSignal` (a :class:`KeyboardInterrupt`), so a run
never stops inside compiled code or half-way through a step: it ends as interrupted at
the last sample it kept. A second signal before that sample (a step that does not end),
or one while no run is integrating (loading the model, plotting), raises
:class:`StopSignal` at once.

:func:`stop_at_samples` installs such handlers (``flexsim run`` for SIGINT and SIGTERM;
:meth:`flexsim.api.Model.run` for SIGINT when the default Ctrl-C handler is in place).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator

__all__ = ["StopSignal", "request_stop", "check_stop", "polling", "stop_at_samples"]


class StopSignal(KeyboardInterrupt):
    """A run ended by a signal: results kept, ``status = "interrupted"``.

    Parameters
    ----------
    signum
        The signal number.
    """

    def __init__(self, signum: int):
        self.signum = int(signum)
        self.signal_name = signal.Signals(signum).name
        super().__init__(self.signal_name)


#: signals received and not yet acted on (by the run loop at its next sample)
_pending: list[int] = []
#: how many run loops are running (nested: a study's run inside a script's)
_polling = [0]


def request_stop(signum: int) -> bool:
    """Ask the running simulation to stop at its next output sample.

    Returns False when none is running or a request is already pending: the caller (a
    signal handler) then raises :class:`StopSignal` at once.
    """
    if _polling[0] == 0 or _pending:
        return False
    _pending.append(int(signum))
    return True


def check_stop() -> None:
    """Raise :class:`StopSignal` for a pending request (the run loop, after a sample).

    Only a run loop in the main thread acts on it: that is where signal handlers run, and
    only its loop is counted by :func:`polling`."""
    if _pending and threading.current_thread() is threading.main_thread():
        signum = _pending[0]
        _pending.clear()
        raise StopSignal(signum)


@contextlib.contextmanager
def polling() -> Iterator[None]:
    """Mark a run loop that calls :func:`check_stop` at its samples (a request left when the
    last one ends, after its final sample, is dropped: the run completed).

    A loop in another thread (an FMU's worker, a study's thread) is not counted: a signal
    then stops the main thread at once, as without a run, instead of waiting for a sample
    that thread may never reach (an FMU worker blocked on its master)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _polling[0] += 1
    try:
        yield
    finally:
        _polling[0] -= 1
        if _polling[0] == 0:
            _pending.clear()


def _stop(signum, frame) -> None:
    if not request_stop(signum):
        raise StopSignal(signum)


@contextlib.contextmanager
def stop_at_samples(signals=(signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Within the block, ``signals`` end a run at its next output sample (module doc).

    In the main thread only (elsewhere no handler can be installed: a no-op). The previous
    handlers are restored on exit.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = {s: signal.signal(s, _stop) for s in signals}
    try:
        yield
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)
