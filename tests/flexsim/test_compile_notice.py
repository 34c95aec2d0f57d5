"""The compile notice of a first run (issue 13 item 7): one line while numba compiles the
kernels, none when they come from its cache; the results do not depend on which."""

from __future__ import annotations

import logging

import pytest

from flexsim import compile_notice


def _probe(module: str):
    """A fresh numba function that appears to live in ``module`` (never cached: each call of
    this helper compiles once)."""
    from numba import njit

    ns: dict = {}
    exec("def probe(x):\n    return 2.0 * x\n", ns)
    fn = ns["probe"]
    fn.__module__ = module
    return njit(cache=False)(fn)


@pytest.fixture
def fresh_listener():
    compile_notice.uninstall()
    compile_notice.install()
    yield
    compile_notice.uninstall()


def _notices(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == "flexsim.compile_notice"]


def test_first_compile_of_a_flexsim_kernel_is_announced_once(fresh_listener, caplog):
    with caplog.at_level(logging.INFO, logger="flexsim.compile_notice"):
        _probe("tests.somewhere")(1.0)           # not a flexsim kernel: no word
        assert _notices(caplog) == []
        _probe("flexsim.mbs.probe")(1.0)         # compiles: the notice, at WARNING
        _probe("flexsim.mbs.probe2")(1.0)        # a second compile says nothing more
    assert _notices(caplog) == [compile_notice.MESSAGE]
    (rec,) = [r for r in caplog.records if r.name == "flexsim.compile_notice"]
    assert rec.levelno == logging.WARNING       # the CLI shows WARNING by default


def test_install_is_idempotent(fresh_listener, caplog):
    compile_notice.install()
    with caplog.at_level(logging.INFO, logger="flexsim.compile_notice"):
        _probe("flexsim.mbs.probe3")(1.0)
    assert _notices(caplog) == [compile_notice.MESSAGE]  # one listener, one line


# The cold/warm subprocess pair (the line once on an empty cache, never on a warm one, and
# identical results) is tests/flexsim/mechanics/test_cold_cache.py: one slow test, not two.
