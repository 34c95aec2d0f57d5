"""The studies' logic on a stand-in runner with known errors (no simulator involved)."""

from __future__ import annotations

import csv
import json
import math
import tomllib

import numpy as np
import pytest
from fake_runner import C, FakeRunner, adaptive

from flexsim.errors import FlexsimError
from flexsim.studies.metrics import ReferenceCache, compute_reference, signal_errors, signal_scale
from flexsim.studies.modes import ModeCandidate, ModelOrder, order_search, write_modes
from flexsim.studies.precision import precision_study, write_precision
from flexsim.studies.runs import Method, RunOutcome, RunSettings, parse_method
from flexsim.studies.stability import classify, stability_study, write_stability
from flexsim.studies.variants import absolute_paths, dumps_toml, variant_data


def _study(tmp_path, runner, **kw):
    args = dict(integrators=["a", "fixed"], tolerances=[1e-3, 1e-4], steps=[1e-2, 1e-3], runner=runner,
                reference="a", reference_tolerance=1e-9, cache_dir=tmp_path / "cache", adaptive=adaptive,
                name="fake")
    args.update(kw)
    return precision_study(None, **args)


def test_precision_errors_are_the_injected_ones(tmp_path):
    study = _study(tmp_path, FakeRunner())
    got = {(p.method, p.setting): p.error for p in study.points}
    # error = (e_run - e_ref) / range = C (x - 1e-9) / 2; same sample times; the reference range is
    # 2 + e_ref / 2 (its drift moves the extremes), so equal to 1e-8 relative
    for (method, x), err in got.items():
        assert err == pytest.approx(C * (x - 1e-9) / 2.0, rel=1e-8), (method, x)
    assert [p.setting_name for p in study.points] == ["tolerance"] * 2 + ["step"] * 2
    # reference self error: check at 1e-8 against 1e-9
    assert study.reference_floor == pytest.approx(C * 9e-9 / 2.0, rel=1e-6)
    assert study.cheapest(1e-2).setting == 1e-3 and study.cheapest(1e-9) is None


def test_errors_interpolated_onto_the_reference_grid():
    t = np.linspace(0, 1, 101)
    ref = RunOutcome("ok", "", 1.0, 0.0, t, {"y": np.sin(2 * np.pi * t)})
    tc = np.linspace(0, 1, 1001)
    run = RunOutcome("ok", "", 1.0, 0.0, tc, {"y": np.sin(2 * np.pi * tc) + 0.01})
    # a constant offset 0.01 over a range of 2 (linear interpolation of a fine grid: error 1e-5 at most)
    assert signal_errors(run, ref, ["y"])["y"] == pytest.approx(0.005, abs=1e-5)
    short = RunOutcome("failed", "", 0.5, 0.0, tc[:500], {"y": np.zeros(500)})
    assert signal_errors(short, ref, ["y"])["y"] == math.inf
    assert signal_scale(np.full(5, 3.0)) == 3.0 and signal_scale(np.zeros(5)) == 1.0


def test_reference_is_cached_on_disk(tmp_path):
    r1 = FakeRunner()
    _study(tmp_path, r1, integrators=["a"], tolerances=[1e-3])
    r2 = FakeRunner()
    _study(tmp_path, r2, integrators=["a"], tolerances=[1e-3])
    assert len(r1.calls) == 3 and len(r2.calls) == 1  # the second study reads both references from disk
    assert len(list((tmp_path / "cache").glob("ref-*.npz"))) == 2


def test_unconverged_reference_is_refused(tmp_path):
    # a reference at 1e-3 and its check at 1e-2 differ by C 9e-3 / 2 = 4.5 % of the range
    with pytest.raises(FlexsimError, match="reference has not converged.*tighten"):
        _study(tmp_path, FakeRunner(), reference_tolerance=1e-3)


def test_failed_reference_is_an_error(tmp_path):
    with pytest.raises(FlexsimError, match="reference run .* failed: .*Newton"):
        _study(tmp_path, FakeRunner(), reference="newton")


def test_unknown_signal_is_an_error(tmp_path):
    with pytest.raises(FlexsimError, match=r"signals \['nope'\] are not recorded; recorded: y|not recorded"):
        _study(tmp_path, FakeRunner(), signals=["nope"])


def test_precision_outputs(tmp_path):
    study = _study(tmp_path, FakeRunner(), integrators=["a", "collapses", "fixed"])
    paths = write_precision(study, tmp_path / "out")
    rows = list(csv.DictReader(paths["csv"].open()))
    assert len(rows) == 6 and rows[3]["status"] == "failed" and "underflow" in rows[3]["message"]
    data = json.loads(paths["json"].read_text())
    assert data["points"][3]["error"] == "inf" and data["reference"].startswith("a tol=1e-09")
    assert paths["png"].stat().st_size > 10_000
    assert "| collapses | tolerance | 1e-04 | failed |" in paths["md"].read_text()


@pytest.mark.parametrize("name, verdict", [("explodes", "divergence"), ("slow", "budget"),
                                           ("drifts", "drift"), ("newton", "divergence"), ("a", "ok")])
def test_classify(name, verdict):
    out = FakeRunner()(None, RunSettings(integrator=name, tolerance=1e-5))
    assert classify(out, drift_tolerance=1e-6)[0] == verdict


def test_classify_step_collapse_wrong_and_other():
    out = FakeRunner()(None, RunSettings(integrator="collapses", tolerance=1e-5))
    assert classify(out) == ("step-collapse", out.message)
    ok = FakeRunner()(None, RunSettings(integrator="a", tolerance=1e-5))
    verdict, reason = classify(ok, errors={"y": 0.2}, wrong_threshold=0.05)
    assert verdict == "wrong" and "error 2.00e-01 (y) > 0.05" in reason
    odd = RunOutcome("failed", "at t = 1 s: something else", 1.0, 0.0, np.zeros(1), {})
    assert classify(odd) == ("failed", "at t = 1 s: something else")
    # the monitor's runaway stop: the model fails, not the method (its message mentions a
    # growing deflection, not a step size or a divergence of Newton's method)
    runaway = RunOutcome("failed", "at t = 2.65 s: body beam: elastic runaway: the effective elastic stiffness "
                         "lost positive definiteness ...; likely cause: second-order terms are off", 2.65, 0.0,
                         np.zeros(1), {})
    assert classify(runaway) == ("wrong", runaway.message)
    assert classify(ok, budget=1e-9)[0] == "budget"  # finished but over the budget


def test_stability_map(tmp_path):
    smap = stability_study(None, integrators=["a", "collapses", "slow", "drifts", "fixed"], tolerances=[1e-2, 1e-5],
                           steps=[1e-1, 1e-4], runner=FakeRunner(), reference="a", reference_tolerance=1e-9,
                           adaptive=adaptive, drift_tolerance=1e-6, wrong_threshold=0.01, name="fake")
    got = {(c.method, c.setting): c.verdict for c in smap.cells}
    # error C tol / 2: 5e-2 at 1e-2 ("wrong" above 1 %), 5e-5 at 1e-5
    assert got == {("a", 1e-2): "wrong", ("a", 1e-5): "ok", ("collapses", 1e-2): "wrong",
                   ("collapses", 1e-5): "step-collapse", ("slow", 1e-2): "budget", ("slow", 1e-5): "budget",
                   ("drifts", 1e-2): "drift", ("drifts", 1e-5): "drift", ("fixed", 1e-1): "wrong",
                   ("fixed", 1e-4): "ok"}
    lim = {r["method"]: r for r in smap.limits()}
    assert lim["a"]["loosest_ok"] == 1e-5 and lim["slow"]["failures"] == "budget"
    paths = write_stability(smap, tmp_path)
    assert paths["png"].stat().st_size > 5_000 and paths["csv"].name == "stability-fake.csv"
    assert "| fake | slow | tolerance | - | - | budget |" in paths["md"].read_text()


def test_stability_without_reference_judges_no_run_wrong():
    smap = stability_study(None, integrators=["a"], tolerances=[1e-1], runner=FakeRunner(), reference="newton",
                           adaptive=adaptive)
    assert smap.cells[0].verdict == "ok" and smap.reference.startswith("unavailable")


def test_parse_method():
    m = parse_method("rk45-index1:stabilization=none,baumgarte=50")
    assert m == Method("rk45-index1", {"stabilization": "none", "baumgarte": 50.0})
    assert m.label == "rk45-index1:baumgarte=50.0,stabilization=none"
    with pytest.raises(FlexsimError, match="expected key=value"):
        parse_method("gen-alpha:rho")
    with pytest.raises(FlexsimError, match="expected an integrator name"):
        parse_method(":x=1")


# ------------------------------------------------------------------ model order
#: Fake modal bodies: body A's modes at 2, 10, 50 Hz, body B's at 5, 200 Hz.
CANDS = {"A": [ModeCandidate("A", k, f) for k, f in [(1, 2.0), (2, 10.0), (3, 50.0)]],
         "B": [ModeCandidate("B", ("bending_xz", k), f) for k, f in [(1, 5.0), (2, 200.0)]]}
#: Second-order terms change the signal by SO_EFFECT (A) and 1e-7 (B).
SO_EFFECT = {"A": 0.05, "B": 1e-7}


def fake_evaluate(order: ModelOrder) -> RunOutcome:
    """Signal = sin + a constant: 1/f^2 per kept mode + first-order penalties (so the range stays 2)."""
    t = np.linspace(0, 1, 101)  # samples at the extremes of sin: range exactly 2
    amp = sum(1.0 / c.frequency**2 for b, cs in CANDS.items() for c in cs if c.key in order.modes[b])
    amp += sum(SO_EFFECT[b] * 2.0 for b in order.modes if not order.second_order[b] and order.modes[b])
    y = np.sin(2 * np.pi * t) + amp
    return RunOutcome("ok", "", 1.0, 0.01 * (1 + order.size), t, {"y": y})


def test_order_search_stops_at_the_smallest_converged_model(tmp_path):
    # contributions / range 2: 2 Hz 0.125, 5 Hz 0.02, 10 Hz 5e-3, 50 Hz 2e-4, 200 Hz 1.25e-5
    st = order_search(CANDS, fake_evaluate, ["y"], tol=1e-3, model="fake")
    assert st.second_order_matters["A"] == pytest.approx(0.05) and st.second_order_matters["B"] < 1e-6
    assert dict(st.chosen.order.second_order) == {"A": True, "B": False}
    # ladder by frequency: rigid, +2 Hz, +5 Hz, +10 Hz, +50 Hz (change 2e-4 < 1e-3: stop)
    ladder = [s for s in st.steps if s.stage == "modes"]
    assert [s.order.size for s in ladder] == [0, 1, 2, 3, 4]
    assert st.chosen.order.modes == {"A": (1, 2), "B": (("bending_xz", 1),)}
    # against the full model the chosen one misses the 50 Hz and 200 Hz modes and has B first-order
    assert st.chosen.error_vs_full == pytest.approx((1 / 50**2 + 1 / 200**2 - 2 * SO_EFFECT["B"]) / 2, rel=1e-9)
    paths = write_modes(st, tmp_path)
    assert json.loads(paths["json"].read_text())["chosen_size"] == 3 and paths["png"].stat().st_size > 5_000


def test_order_search_patience_and_full_sweep():
    st = order_search(CANDS, fake_evaluate, ["y"], tol=1e-3, patience=2, full_sweep=True)
    assert [s.order.size for s in st.steps if s.stage == "modes"] == [0, 1, 2, 3, 4, 5]
    assert st.chosen.order.size == 3  # the 50 Hz and 200 Hz additions were both quiet


def test_order_search_starts_from_the_lowest_modes_if_rigid_fails():
    def evaluate(order):
        if order.size == 0:
            return RunOutcome("failed", "at t = 0 s: singular mass matrix", 0.0, 0.0, np.zeros(1), {"y": np.zeros(1)})
        return fake_evaluate(order)

    st = order_search(CANDS, evaluate, ["y"], tol=1e-3)
    ladder = [s for s in st.steps if s.stage == "modes"]
    assert ladder[0].status == "failed" and ladder[1].order.size == 2 and ladder[1].added == "lowest mode of each body"


def test_order_search_errors():
    with pytest.raises(FlexsimError, match="no flexible body"):
        order_search({}, fake_evaluate, ["y"], tol=1e-3)
    with pytest.raises(FlexsimError, match="tol must be positive"):
        order_search(CANDS, fake_evaluate, ["y"], tol=0.0)


# ------------------------------------------------------------------ TOML variants
@pytest.mark.parametrize("data", [
    {"simulation": {"t_end": 1.0, "tolerance": 1e-6, "max_cpu_time": float("inf"), "second_order": False},
     "bodies": {"b": {"type": "beam", "modes": {"bending_xz": [1, 2], "axial": []}, "damping": 0.01,
                      "section": {"type": "rectangle", "width": 0.1, "height": 0.02},
                      "frames": {"tip": {"position": [1, 0, 0]}}}},
     "joints": {"j": {"type": "revolute", "drive": {"type": "table", "time": [0, 1], "position": [0.0, 1.5]}}},
     "outputs": {"signals": ["joints.j.position", "bodies.b.node.\"x y\".displacement.z"], "plot": True},
     "world": {"frames": {"hub": {"position": [0, 0, 0]}}, "odd key": {"x": [{"a": 1}, {"b": "c"}]}}},
    {"a": {}}])
def test_toml_writer_round_trip(data):
    assert tomllib.loads(dumps_toml(data)) == data


def test_variant_paths_and_changes(tmp_path):
    data = {"bodies": {"rod": {"type": "modal", "sid": "rod.sid.h5", "mesh": "/abs/x.obj", "damping": [0.1, 0.2]},
                       "box": {"type": "rigid", "shape": {"mesh": "box.obj"}}}}
    out = absolute_paths(data, tmp_path)
    assert out["bodies"]["rod"]["sid"] == str(tmp_path / "rod.sid.h5") and out["bodies"]["rod"]["mesh"] == "/abs/x.obj"
    assert out["bodies"]["box"]["shape"]["mesh"] == str(tmp_path / "box.obj")
    v = variant_data(data, signals=["s"], bodies={"rod": {"modes": [2], "damping": None}})
    assert v["bodies"]["rod"]["modes"] == [2] and "damping" not in v["bodies"]["rod"]
    assert v["outputs"] == {"signals": ["s"], "plot": False} and "modes" not in data["bodies"]["rod"]
    with pytest.raises(FlexsimError, match="no body 'nope'; bodies: rod, box"):
        variant_data(data, bodies={"nope": {}})


# ------------------------------------------------------------------ the real runner's guards
def test_runner_records_an_unexpected_simulator_error_as_a_failed_run(tmp_path, monkeypatch):
    import study_models as sm

    import flexsim
    import flexsim.simulate
    from flexsim.studies.runs import model_hash, simulator_runner

    spec = flexsim.load(sm.pendulum(tmp_path, t_end=0.2)).spec

    def broken(system, settings, on_output=None, progress=None):
        on_output(0.0, {"signals/joints.pin.position": 0.5, "signals/bodies.bob.position.x": 0.2})
        raise KeyError("bodies/bob/q")

    monkeypatch.setattr(flexsim.simulate, "simulate", broken)
    out = simulator_runner(spec, RunSettings(max_cpu_time=5.0))
    assert out.status == "failed" and out.message == "at t = 0 s: stopped by KeyError: 'bodies/bob/q'"
    assert out.time.tolist() == [0.0] and out.signals["joints.pin.position"].tolist() == [0.5]
    (tmp_path / "b").mkdir()
    other = flexsim.load(sm.pendulum(tmp_path / "b", t_end=0.3)).spec
    assert model_hash(spec) != model_hash(other) and model_hash(spec) == model_hash(flexsim.load(spec.path).spec)
