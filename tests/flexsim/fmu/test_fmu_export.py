"""``flexsim fmu``: the FMU simulated by FMPy (an independent FMI importer) against
``flexsim run`` driven by the same inputs.

FMPy applies an input at each communication point t_k and holds it over the step to
t_k+1; its recorder shows at t_k+1 the value applied over (t_k, t_k+1]. The reference run
uses a ``hold`` function with exactly those values over exactly those intervals (break
times shifted by 1e-9 s so that the last-bit rounding of FMPy's time grid against the
integrator's output grid cannot put a step end on the wrong side of a break; no step of
the runs is shorter than 1e-6 s, so no evaluation falls in the shifted sliver). The FMU
runs flexsim with the same integrator, steps and error control, so its outputs agree to
round-off: required <= 1e-6 of each output's range, the issue's criterion.
"""

from __future__ import annotations

import sys
import shutil
from pathlib import Path

import numpy as np
import pytest

import flexsim
from flexsim.errors import FlexsimError, ModelFileError

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "control"))
from control_helpers import arm_model  # noqa: E402

fmpy = pytest.importorskip("fmpy", reason="the test extra installs fmpy")
pytest.importorskip("pythonfmu", reason="the test extra installs pythonfmu")

FORCES = """
[forces.ctrl]
type = "pid"
joint = "motor"
setpoint = {{ type = "{ref}", {ref_keys} }}
kp = 50.0
ki = 20.0
kd = 10.0
limit = 30.0

[forces.ext]
type = "torque"
body = "arm"
direction = [0.0, 0.0, 1.0]
function = {{ type = "{tau}", {tau_keys} }}

[outputs]
signals = ["joints.motor.position", "joints.motor.velocity", "forces.ctrl.force"]

[fmu]
outputs = ["joints.motor.position", "joints.motor.velocity", "forces.ctrl.force"]
parameters = ["forces.ctrl.kp"]
"""

INPUTS = {"ref": 'name = "ref", default = 0.0', "tau": 'name = "tau", default = 0.0'}


def _fmu_model(tmp_path, integrator):
    return arm_model(tmp_path, FORCES.format(ref="input", ref_keys=INPUTS["ref"], tau="input",
                                             tau_keys=INPUTS["tau"]),
                     integrator=integrator, t_end=1.0, name="arm_fmu.toml")


def _hold(times, values) -> str:
    t = ", ".join(f"{x + 1e-9:.17g}" for x in times)
    v = ", ".join(f"{x:.17g}" for x in values)
    return f"time = [{t}], value = [{v}]"


def _simulate_fmu(fmu, **kw):
    t = np.linspace(0.0, 1.0, 21)
    sig = np.array(list(zip(t, np.where(t >= 0.2, 1.0, 0.0), 0.5 * np.sin(3.0 * t))),
                   dtype=[("time", float), ("ref", float), ("tau", float)])
    return fmpy.simulate_fmu(str(fmu), stop_time=1.0, output_interval=0.01, input=sig,
                             output=["ref", "tau", "joints.motor.position",
                                     "joints.motor.velocity", "forces.ctrl.force"], **kw)


@pytest.mark.parametrize("integrator", ["gen-alpha", "rk45-index1"])
def test_fmu_matches_flexsim_run(tmp_path, integrator):
    model = _fmu_model(tmp_path, integrator)
    fmu = tmp_path / "arm.fmu"
    from flexsim.fmu.export import build_fmu

    build_fmu(model, fmu)
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu)) == []
    res = _simulate_fmu(fmu)
    t = res["time"]
    assert np.allclose(t, np.arange(101) * 0.01, atol=1e-12)
    # recorded at t_k+1: the value applied over (t_k, t_k+1]
    ref_hold = _hold(t[:-1], res["ref"][1:])
    tau_hold = _hold(t[:-1], res["tau"][1:])
    assert np.ptp(res["ref"]) == 1.0 and np.ptp(res["tau"]) > 0.4  # both inputs do change
    run_model = arm_model(tmp_path, FORCES.format(ref="hold", ref_keys=ref_hold, tau="hold",
                                                  tau_keys=tau_hold),
                          integrator=integrator, t_end=1.0, name="arm_run.toml")
    run = flexsim.load(run_model).run(None)
    assert run.status == "ok", run.message
    r = run.results
    assert np.allclose(r.time, t, atol=1e-12)
    for name in ("joints.motor.position", "joints.motor.velocity", "forces.ctrl.force"):
        a, b = res[name], r.signal(name)
        assert np.abs(a - b).max() <= 1e-6 * np.ptp(b), name


def test_fmu_parameter_changes_the_run(tmp_path):
    """kp = 80 set as a start value: the FMU equals flexsim run with kp = 80 and differs
    from the default kp = 50."""
    model = _fmu_model(tmp_path, "rk45-index1")
    fmu = tmp_path / "arm.fmu"
    from flexsim.fmu.export import build_fmu

    build_fmu(model, fmu)
    base = _simulate_fmu(fmu)
    stiff = _simulate_fmu(fmu, start_values={"forces.ctrl.kp": 80.0})
    t = base["time"]
    holds = {k: _hold(t[:-1], base[k][1:]) for k in ("ref", "tau")}
    text = FORCES.format(ref="hold", ref_keys=holds["ref"], tau="hold", tau_keys=holds["tau"])
    run = flexsim.load(arm_model(tmp_path, text.replace("kp = 50.0", "kp = 80.0"),
                                 integrator="rk45-index1", t_end=1.0, name="kp80.toml")).run(None)
    th = run.results.signal("joints.motor.position")
    assert np.abs(stiff["joints.motor.position"] - th).max() <= 1e-6 * np.ptp(th)
    assert np.abs(base["joints.motor.position"] - th).max() > 1e-3  # kp matters


def test_model_without_fmu_table(tmp_path):
    path = arm_model(tmp_path, '[outputs]\nsignals = ["joints.motor.position"]\n')
    from flexsim.fmu.export import build_fmu

    with pytest.raises(ModelFileError, match=r"\[fmu\].*no \[fmu\] table"):
        build_fmu(path, tmp_path / "x.fmu")


def test_fmu_table_errors(tmp_path):
    text = FORCES.format(ref="input", ref_keys=INPUTS["ref"], tau="input", tau_keys=INPUTS["tau"])
    bad = {
        'outputs = ["joints.motor.position", "joints.motor.velocity", "forces.ctrl.force"]':
            ('outputs = ["joints.motor.angle"]', r"fmu\.outputs\[0\].*unknown joint quantity 'angle'"),
        'parameters = ["forces.ctrl.kp"]':
            ('parameters = ["forces.ctrl.kpp"]', r"fmu\.parameters\[0\].*no key 'kpp'; did you mean 'kp'"),
    }
    for old, (new, match) in bad.items():
        path = arm_model(tmp_path, text.replace(old, new), name="bad.toml")
        with pytest.raises(ModelFileError, match=match):
            flexsim.load(path)
    path = arm_model(tmp_path, text.replace('parameters = ["forces.ctrl.kp"]',
                                            'parameters = ["joints.motor.type"]'), name="bad.toml")
    with pytest.raises(ModelFileError, match=r"not a plain number"):
        flexsim.load(path)
    path = arm_model(tmp_path, text.replace('parameters = ["forces.ctrl.kp"]',
                                            'inputs = ["taus"]'), name="bad.toml")
    with pytest.raises(ModelFileError, match=r"fmu\.inputs\[0\].*no input function named 'taus'; "
                                             r"did you mean 'tau'"):
        flexsim.load(path)


def test_output_name_must_end_in_fmu(tmp_path):
    from flexsim.fmu.export import build_fmu

    with pytest.raises(FlexsimError, match=r"must end in \.fmu"):
        build_fmu(_fmu_model(tmp_path, "gen-alpha"), tmp_path / "arm.zip")


def test_integrator_must_end_steps_on_communication_points(tmp_path):
    from flexsim.fmu.export import build_fmu

    with pytest.raises(ModelFileError, match=r"simulation\.integrator.*one of gen-alpha, "
                                             r"gen-alpha-fixed, rk45-index1, got 'radau-index1'"):
        build_fmu(_fmu_model(tmp_path, "radau-index1"), tmp_path / "arm.fmu")


SHARED_SID = Path(__file__).resolve().parents[3] / ".." / "shared" / "sid_examples" / "example.sid_fem"

FREE_ROD = """
[simulation]
t_end = 0.1
integrator = "gen-alpha"
tolerance = 1e-7
output_step = 0.01

[bodies.rod]
type = "modal"
sid = "../sids/rod.sid_fem"

[joints.pin]
type = "revolute"
body1 = "world"
body2 = "rod"
axis = [0.0, 0.0, 1.0]

[forces.law]
type = "python"
function = "laws:push"
inputs = ["joints.pin.velocity"]
joint = "pin"

[outputs]
signals = ["joints.pin.position", "bodies.rod.q.1"]

[fmu]
outputs = ["joints.pin.position", "bodies.rod.q.1"]
"""


def test_fmu_packs_sid_file_and_law_module(tmp_path):
    """A modal body's SID file outside the model directory and a force-law module beside the
    model are packed: the FMU runs after both directories are gone, and its outputs equal
    those of flexsim run (no inputs: the same run)."""
    if not SHARED_SID.is_file():
        pytest.skip("../shared/sid_examples not available")
    src = tmp_path / "src"
    (src / "model").mkdir(parents=True)
    (src / "sids").mkdir()
    shutil.copy(SHARED_SID, src / "sids" / "rod.sid_fem")
    (src / "model" / "laws.py").write_text("def push(t, values):\n    return 1e3 - 10.0 * values[0]\n")
    model = src / "model" / "rod.toml"
    model.write_text(FREE_ROD)
    run = flexsim.load(model).run(None)
    assert run.status == "ok", run.message
    from flexsim.fmu.export import build_fmu

    fmu = build_fmu(model, tmp_path / "rod.fmu")
    shutil.rmtree(src)
    res = fmpy.simulate_fmu(str(fmu), stop_time=0.1, output_interval=0.01,
                            output=["joints.pin.position", "bodies.rod.q.1"])
    for name in ("joints.pin.position", "bodies.rod.q.1"):
        ref = run.results.signal(name)
        assert np.ptp(ref) > 0.0  # it moves and deforms
        assert np.abs(res[name] - ref).max() <= 1e-6 * np.ptp(ref), name
