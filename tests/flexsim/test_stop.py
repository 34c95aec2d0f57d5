"""``flexsim.stop``: a signal handler's stop request, taken by the run loop at its samples.

The end-to-end cases (a real run ended at the next sample; ``flexsim run`` under SIGINT and
SIGTERM in a subprocess) are in tests/flexsim/test_api_run.py and tests/cli/test_run_faults.py.
"""

from __future__ import annotations

import pytest


def test_stop_requests_are_taken_at_samples_only_while_a_run_polls():
    """Outside a run a signal stops at once; inside, the first request waits for the next
    sample and a second one (a step that does not end) stops at once."""
    from flexsim.stop import StopSignal, check_stop, polling, request_stop

    assert request_stop(15) is False  # no run: the handler raises at once
    check_stop()  # nothing pending: no-op
    with polling():
        assert request_stop(15) is True
        assert request_stop(2) is False  # the second signal: at once
        with pytest.raises(StopSignal, match="SIGTERM") as info:
            check_stop()
        assert info.value.signum == 15 and isinstance(info.value, KeyboardInterrupt)
        check_stop()  # taken once
        assert request_stop(2) is True
    check_stop()  # the run ended after its last sample: the request is dropped


def test_a_run_loop_in_another_thread_does_not_defer_the_main_threads_signal():
    """An FMU's worker thread runs its loop inside ``polling()`` and may block on its
    master for ever (an instance never terminated). Signals run their handlers in the main
    thread, so such a loop must not turn a later SIGINT into a request nobody takes: the
    handler raises at once, as without a run."""
    import threading

    from flexsim.stop import check_stop, polling, request_stop

    entered, release = threading.Event(), threading.Event()

    def blocked_loop():
        with polling():
            entered.set()
            release.wait(10.0)
            check_stop()  # not the main thread: never raises

    worker = threading.Thread(target=blocked_loop, daemon=True)
    worker.start()
    try:
        assert entered.wait(10.0)
        assert request_stop(2) is False  # no main-thread run: the handler raises at once
    finally:
        release.set()
        worker.join(10.0)
    assert not worker.is_alive()
