"""Flexible-arm example: PID closed loop against the analytic rigid-arm response, the effect of
the elastic modes, the Python-law variant, and the FMU driven by FMPy (README.md)."""

from __future__ import annotations

import numpy as np
import pytest

import arm_analysis as aa
import flexsim

KP, KD = 116.2, 12.33  # model.toml's gains
DT = 0.005  # output step [s]


@pytest.fixture(scope="module")
def rigid():
    m = flexsim.load(aa.RIGID)
    res = m.run(None)
    assert res.status == "ok", res.message
    return m, res.results


@pytest.fixture(scope="module")
def flexible():
    res = flexsim.load(aa.MODEL).run(None)
    assert res.status == "ok", res.message
    return res.results


def _J(model) -> float:
    return float(model.bodies["arm"].sid.J.m0.ravel()[2])  # about the motor axis (end a)


def test_rigid_pd_is_the_second_order_step_response(rigid):
    """theta(t) against the closed form; overshoot against exp(-pi zeta / sqrt(1 - zeta^2))
    and the 2 % settling time against that of the closed form. Bounds: 2e-4 rad on the
    trajectory (gen-alpha at tolerance 1e-7, measured 2.1e-5), 1e-3 on the overshoot (the
    5 ms samples miss the peak by 0.5 th'' (dt/2)^2 ~ 5e-5; measured 2e-5), one output step
    plus 1 ms on the settling time (sampled on the 5 ms grid)."""
    model, r = rigid
    J = _J(model)
    t, th = r.time, r.signal("joints.motor.position")
    assert np.abs(th - aa.second_order_step(t, J, KP, KD)).max() < 2e-4
    assert aa.overshoot(th) == pytest.approx(aa.overshoot_formula(J, KP, KD), abs=1e-3)
    fine = np.linspace(0.0, t[-1], 400001)
    ts = aa.settling_time(fine, aa.second_order_step(fine, J, KP, KD))
    assert abs(aa.settling_time(t, th) - ts) <= DT + 1e-3


def test_rigid_pid_is_the_third_order_response(rigid):
    """With ki = 150 N m/(rad s) (third order, poles -3.97 +- 7.83j, -1.49 1/s): the run
    against scipy.signal's step response of the transfer function; the same bounds."""
    model, _ = rigid
    ki = 150.0
    res = model.with_values({"forces.ctrl.ki": ki}).run(None)
    assert res.status == "ok", res.message
    t, th = res.results.time, res.results.signal("joints.motor.position")
    fine = np.linspace(0.0, t[-1], 400001)
    y, poles = aa.third_order_step(fine, _J(model), KP, ki, KD)
    assert np.all(poles.real < 0.0)
    assert np.abs(th - np.interp(t, fine, y)).max() < 2e-4
    assert aa.overshoot(th) == pytest.approx(aa.overshoot(y), abs=1e-3)
    assert abs(aa.settling_time(t, th) - aa.settling_time(fine, y)) <= DT + 1e-3


def test_elastic_modes_add_tip_deflection(rigid, flexible):
    """The step torque kp x 1 rad accelerates the hub at alpha0 = kp / J; the link's inertia
    load m' alpha0 x bends it like a cantilever under a linearly growing load, quasi-static
    tip deflection 11 m' alpha0 L^5 / (120 EI) = 3.65 cm (beam theory). The dynamic peak lies
    between 1 and 2 times that (a suddenly applied load that then decays; measured 1.14); the
    tip tracks worse than on the rigid arm (tip angle error th + v_tip / L)."""
    model, r = rigid
    t = flexible.time
    v = flexible.signal("bodies.arm.node.b.displacement.y")
    EI = 210e9 * 0.05 * 0.01 ** 3 / 12.0  # steel, 50 mm x 10 mm strip bending in its thin direction
    m_per_l, L = 7850.0 * 0.05 * 0.01, 1.0
    quasi = 11.0 * m_per_l * (KP / _J(model)) * L ** 5 / (120.0 * EI)
    assert 1.0 <= np.abs(v).max() / quasi <= 2.0
    tip_flex = 1.0 - (flexible.signal("joints.motor.position") + v / L)
    tip_rigid = 1.0 - r.signal("joints.motor.position")
    assert np.allclose(t, r.time)
    assert np.sqrt(np.mean(tip_flex ** 2)) > np.sqrt(np.mean(tip_rigid ** 2))
    # the flexible arm settles too: the elastic mode (8.4 Hz, 1 % damping) rings out
    assert np.abs(v[t > 1.5]).max() < 0.05 * np.abs(v).max()


def test_python_law_variant_equals_the_pid(flexible):
    """controller.py:pd is the same law as the pid element: agreement to the integrator's
    tolerance (1e-7 rad; the two compute the same torque, measured difference 0)."""
    res = flexsim.load(aa.PYTHON).run(None)
    assert res.status == "ok", res.message
    diff = res.results.signal("joints.motor.position") - flexible.signal("joints.motor.position")
    assert np.abs(diff).max() <= 1e-7


def test_fmu_of_the_example_driven_by_fmpy(tmp_path):
    """The example's FMU with FMPy applying a disturbance torque pulse (5 N m at the tip from
    0.5 to 0.7 s) against flexsim run with the same values held over the same intervals
    (the disturbance as a hold function): every output within 1e-6 of its range at the
    communication points (tests/flexsim/fmu explains the hold and the 1e-9 s shift)."""
    fmpy = pytest.importorskip("fmpy", reason="the test extra installs fmpy")
    pytest.importorskip("pythonfmu", reason="the test extra installs pythonfmu")
    from fmpy.validation import validate_fmu

    from flexsim.fmu.export import build_fmu

    fmu = build_fmu(aa.MODEL, tmp_path / "arm.fmu")
    assert validate_fmu(str(fmu)) == []
    outputs = ["joints.motor.position", "bodies.arm.node.b.displacement.y", "forces.ctrl.force"]
    sig = np.array([(0.0, 0.0), (0.5, 0.0), (0.5, 5.0), (0.7, 5.0), (0.7, 0.0), (2.0, 0.0)],
                   dtype=[("time", float), ("disturbance", float)])
    res = fmpy.simulate_fmu(str(fmu), stop_time=2.0, output_interval=DT, input=sig,
                            output=["disturbance"] + outputs)
    t = res["time"]
    applied = res["disturbance"][1:]  # at t_k+1: the value applied over (t_k, t_k+1]
    assert applied.max() == 5.0 and applied.min() == 0.0
    times = ", ".join(f"{x + 1e-9:.17g}" for x in t[:-1])
    values = ", ".join(f"{x:.17g}" for x in applied)
    text = aa.MODEL.read_text().replace(
        'function = { type = "input", name = "disturbance", default = 0.0 }',
        f'function = {{ type = "hold", time = [{times}], value = [{values}] }}')
    path = tmp_path / "model_hold.toml"
    path.write_text(text)
    run = flexsim.load(path).run(None)
    assert run.status == "ok", run.message
    assert np.allclose(run.results.time, t, atol=1e-12)
    for name in outputs:
        ref = run.results.signal(name)
        assert np.abs(res[name] - ref).max() <= 1e-6 * np.ptp(ref), name
