"""Study charts draw mechanism signals and elastic signals in separate panels."""

from __future__ import annotations

import base64
import math

import numpy as np
import pytest
from fake_runner import T_END, FakeRunner, adaptive, injected_error

from flexsim.studies.metrics import ELASTIC, MECHANISM, is_elastic_signal, signal_groups
from flexsim.studies.modes import ModeCandidate, order_search, write_modes
from flexsim.studies.output import collecting_charts
from flexsim.studies.precision import precision_study, write_precision
from flexsim.studies.runs import RunOutcome

MECH, ELAS = "joints.slide.position", "bodies.rod.q.1"
#: the elastic signal's injected error is this many times the mechanism's
ELASTIC_FACTOR = 30.0


def test_signal_groups():
    names = ["joints.drive.position", "bodies.crank.q.1", "forces.fric.force", "bodies.rod.qd.2",
             "bodies.arm.node.b.displacement.y", "bodies.slider.position.x", "bodies.rod.stress.vm"]
    assert [is_elastic_signal(n) for n in names] == [False, True, False, True, True, False, True]
    g = signal_groups(names)
    assert g[MECHANISM] == ("joints.drive.position", "forces.fric.force", "bodies.slider.position.x")
    assert g[ELASTIC] == ("bodies.crank.q.1", "bodies.rod.qd.2", "bodies.arm.node.b.displacement.y",
                          "bodies.rod.stress.vm")
    assert list(signal_groups(["joints.a.position"])) == [MECHANISM]  # empty groups left out


class TwoSignalRunner(FakeRunner):
    """The fake runs with a mechanism signal (error e / 2 of its range) and an elastic one
    (ELASTIC_FACTOR x that)."""

    def __call__(self, model, settings) -> RunOutcome:
        out = super().__call__(model, settings)
        e = injected_error(settings)
        t = out.time
        base = np.sin(2 * math.pi * t / T_END)
        return RunOutcome(out.status, out.message, out.t_reached, out.cpu_time, t,
                          {MECH: base + e * t / T_END, ELAS: base + ELASTIC_FACTOR * e * t / T_END}, out.stats)


def _panels(charts):
    (png, figures, _), = charts
    return {f["layout"]["title"]["text"]: f for f in figures}


def test_precision_chart_has_a_panel_per_group_with_its_own_errors(tmp_path):
    study = precision_study(None, integrators=["a"], tolerances=[1e-3, 1e-4], runner=TwoSignalRunner(),
                            reference="a", reference_tolerance=1e-9, adaptive=adaptive, name="fake")
    with collecting_charts() as charts:
        write_precision(study, tmp_path)
    panels = _panels(charts)
    assert set(panels) == {f"{MECHANISM} (1 signals)", f"{ELASTIC} (1 signals)"}
    for title, factor in ((MECHANISM, 1.0), (ELASTIC, ELASTIC_FACTOR)):
        fig = panels[f"{title} (1 signals)"]
        line = next(tr for tr in fig["data"] if tr["name"] == "a")
        y = np.frombuffer(base64.b64decode(line["y"]["bdata"]), dtype="<f8")
        # the panel plots the group's own error: factor x C (tol - 1e-9) / 2 (fake_runner)
        expected = [factor * (injected_error(_s(tol)) - injected_error(_s(1e-9))) / 2.0 for tol in (1e-3, 1e-4)]
        np.testing.assert_allclose(y, expected, rtol=1e-6)
        refline = [tr for tr in fig["data"] if tr["name"].startswith("reference self error")]
        assert refline, fig["data"]
    # the table keeps every signal; the chart's file is written
    assert (tmp_path / "precision-fake.png").stat().st_size > 10_000
    row = study.rows()[0]
    assert row[f"error[{ELAS}]"] == pytest.approx(ELASTIC_FACTOR * row[f"error[{MECH}]"], rel=1e-6)


def _s(tol):
    from flexsim.studies.runs import RunSettings

    return RunSettings(integrator="a", tolerance=tol)


def test_modes_chart_splits_the_groups_when_both_are_scored(tmp_path):
    cands = {"A": [ModeCandidate("A", k, f) for k, f in [(1, 2.0), (2, 10.0)]]}

    def evaluate(order):
        t = np.linspace(0, 1, 101)
        amp = sum(1.0 / f ** 2 for k, f in [(1, 2.0), (2, 10.0)] if k in order.modes["A"])
        return RunOutcome("ok", "", 1.0, 0.01, t, {MECH: np.sin(2 * np.pi * t) + amp,
                                                   ELAS: np.sin(2 * np.pi * t) + 3 * amp})

    st = order_search(cands, evaluate, [MECH, ELAS], tol=1e-3, model="fake")
    last = [s for s in st.steps if s.stage == "modes"][1]
    assert last.errors_vs_full[ELAS] == pytest.approx(3 * last.errors_vs_full[MECH], rel=1e-9)
    with collecting_charts() as charts:
        write_modes(st, tmp_path)
    assert set(_panels(charts)) == {f"{MECHANISM} (1)", f"{ELASTIC} (1)"}


def test_error_against_tolerance_chart_and_table(tmp_path):
    from flexsim.studies.precision import convergence_table, plot_convergence

    study = precision_study(None, integrators=["a", "fixed"], tolerances=[1e-3, 1e-4], steps=[1e-2],
                            runner=TwoSignalRunner(), reference="a", reference_tolerance=1e-9,
                            adaptive=adaptive, name="fake")
    with collecting_charts() as charts:
        plot_convergence(study, tmp_path / "convergence-fake.png")
    panels = _panels(charts)
    assert set(panels) == {f"{MECHANISM} (1 signals)", f"{ELASTIC} (1 signals)"}
    names = {tr["name"] for tr in panels[f"{ELASTIC} (1 signals)"]["data"]}
    assert "a" in names and "fixed" not in names  # fixed-step runs have no tolerance
    assert any(n.startswith("reference check 1e-08") for n in names)
    table = convergence_table(study)
    # one row per adaptive run plus the reference check; the elastic column is 30 x the mechanism's
    assert table.count("\n") == 2 + 2 + 1
    row = next(line for line in table.splitlines() if line.startswith("| a | 1e-03"))
    mech, elas = (float(c) for c in row.strip("|").split("|")[-2:])
    assert elas == pytest.approx(ELASTIC_FACTOR * mech, rel=1e-2)


def test_reference_is_tightened_until_its_self_error_meets_the_target(tmp_path):
    """Fake runs' error is C tol / 2 of the range (C = 10), the elastic signal's 30 x that: the
    first reference (1e-8 against its check 1e-7) has a self error 1.35e-5; each pass a
    decade less, 1e-11 against 1e-10 is the first at most 1e-7 (1.35e-8). Each pass costs
    one run: the previous reference is the new check."""
    runner = TwoSignalRunner()
    kw = dict(integrators=["a"], tolerances=[1e-5], runner=runner, reference="a", adaptive=adaptive,
              name="fake", cache_dir=tmp_path / "cache")
    study = precision_study(None, **kw)
    assert study.reference.startswith("a tol=1e-11")
    # the worst signal is the elastic one: 30 x (1e-10 - 1e-11) C / 2
    assert study.reference_floor == pytest.approx(ELASTIC_FACTOR * 10.0 * 9e-11 / 2.0, rel=1e-3)
    tols = [s.tolerance for s in runner.calls if s.tolerance < 1e-6]
    assert tols == pytest.approx([1e-8, 1e-7, 1e-9, 1e-10, 1e-11])  # one run per pass, no repeats
    # an explicit reference tolerance (or target None) is kept as given
    assert precision_study(None, reference_tolerance=1e-8, **kw).reference.startswith("a tol=1e-08")
    assert precision_study(None, reference_target=None, **kw).reference.startswith("a tol=1e-08")
