"""One line on the terminal while numba compiles the simulator's kernels.

The first run after an install (or after an upgrade of numba, a change of the kernel sources,
a move to another CPU) compiles the kernels of :mod:`flexsim.mbs.kernels` and
:mod:`flexsim.mbs.joint_kernels` (~20 s); later runs load them from numba's cache in
a fraction of a second. Without a word the run would sit at 0 % meanwhile.

Detection: a listener on numba's ``"numba:compile"`` event (:mod:`numba.core.event`). numba
broadcasts it only after its disk cache had no entry for the function and signature, i.e.
exactly when it is about to compile: the cache key (source file stamp, numba version, CPU
model and features, bytecode hash) is numba's own, so there is nothing to replicate and no
guess about which kernels a run will need. The first such event of a flexsim kernel logs
:data:`MESSAGE` once per process at WARNING (shown by the command line at its default
verbosity); later compiles in the process are not announced again. A warm cache gives no
event, hence no line.
"""

from __future__ import annotations

import logging
import threading

log = logging.getLogger(__name__)

#: The line shown when the kernels are compiled.
MESSAGE = "compiling numerical kernels (first run after install only, 10-20 s)..."

#: Modules whose compiled functions trigger the notice (prefixes of ``py_func.__module__``).
PACKAGES = ("flexsim.",)

_lock = threading.Lock()
_state = {"listener": None, "announced": False}


def _make_listener():
    from numba.core import event

    class _FirstCompile(event.Listener):
        """Logs :data:`MESSAGE` at the start of the first compile of a flexsim kernel."""

        def on_start(self, ev) -> None:
            disp = (ev.data or {}).get("dispatcher")
            module = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
            if not module.startswith(PACKAGES):
                return
            with _lock:
                if _state["announced"]:
                    return
                _state["announced"] = True
            log.warning(MESSAGE)

        def on_end(self, ev) -> None:
            pass  # numba iterates over its listeners while broadcasting: stay registered

    return _FirstCompile()


def install() -> None:
    """Listen for the first compile of a flexsim kernel in this process (idempotent; cheap
    once numba is imported). Called by :meth:`flexsim.mbs.System.finalize`, before any kernel
    of a system runs."""
    with _lock:
        if _state["listener"] is not None:
            return
        from numba.core import event

        listener = _make_listener()
        event.register("numba:compile", listener)
        _state["listener"] = listener


def uninstall() -> None:
    """Stop listening and forget an earlier notice (for tests)."""
    with _lock:
        listener, _state["listener"] = _state["listener"], None
        _state["announced"] = False
    if listener is not None:
        from numba.core import event

        try:
            event.unregister("numba:compile", listener)
        except ValueError:  # already removed
            pass
