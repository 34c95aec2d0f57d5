"""The work-precision study's default reference: a method whose error follows the
tolerance, tight enough that its own error is far below the swept runs'."""

from __future__ import annotations

from pathlib import Path

import pytest

from flexsim.model.loader import load_model
from flexsim.studies.precision import default_reference_settings

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("scene, method", [("slider_crank", "radau-index1")])
def test_default_reference_is_a_convergent_method(scene, method):
    """The slider crank's own integrator is gen-alpha, whose global error falls only as
    tol^(2/3) (its 1e-8 and 1e-9 runs differed by 1.0e-3 of the friction force's range):
    the reference is radau-index1 at 1e-3 x the tightest swept tolerance instead."""
    model = load_model(ROOT / "examples" / scene / "model.toml")
    assert model.simulation.integrator == "gen-alpha"
    ref, chk = default_reference_settings(model, (1e-3, 1e-7))
    assert (ref.integrator, chk.integrator) == (method, method)
    assert ref.tolerance == pytest.approx(1e-10) and chk.tolerance == pytest.approx(1e-9)
    # a model whose own integrator converges keeps it; an explicit reference wins
    bench = load_model(ROOT / "benchmarks" / "convergence" / "pendulum.toml")
    assert default_reference_settings(bench, None)[0].integrator == "radau-index1"
    assert default_reference_settings(model, None, reference="rk45-index1")[0].integrator == "rk45-index1"


def test_default_reference_converges_to_the_hand_written_ode(tmp_path):
    """On the small-deflection pendulum (0.02 s, the start of the swing) the default reference
    and its check agree to 1e-7 of every signal's range (issue 15's bar for the
    reference self error), and the reference agrees with the independent DOP853 solution
    of the hand-written ODE (rtol 1e-11) to 1e-7 as well."""
    import importlib.util
    import sys
    from dataclasses import replace

    from flexsim.studies.metrics import ReferenceCache, compute_reference
    from flexsim.studies.runs import simulator_runner

    spec = importlib.util.spec_from_file_location("convergence_benchmark", ROOT / "benchmarks" / "convergence.py")
    cv = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = cv
    spec.loader.exec_module(cv)
    model, ode = cv.load()
    model = replace(model, simulation=replace(model.simulation, t_end=0.02))
    ref_s, chk_s = default_reference_settings(model, None)
    ref = compute_reference(model, simulator_runner, ref_s, chk_s, None, ReferenceCache(None), 1e-7)
    assert ref.floor <= 1e-7, ref.self_error
    times, sig, _ = cv.reference(ode, model, rtol=1e-11)
    errs = cv.errors(times, sig, ref.outcome)
    assert max(errs.values()) < 1e-7, errs
