"""Force-element values as inputs (issue 19 item 1): a law reads another element's value at
the same state; an element reading itself, or a cycle, is refused at load."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import flexsim
from flexsim.errors import ModelFileError

from control_helpers import J_ARM, arm_model

LAW = '''
def scaled(t, values):
    return 0.5 * values[0]   # half the spring's torque again
'''

SPRING = """
[forces.spring]
type = "joint_spring_damper"
joint = "motor"
stiffness = {k}
offset = 1.0
"""

READER = """
[forces.law]
type = "python"
joint = "motor"
function = "law:scaled"
inputs = ["forces.spring.force"]
"""


@pytest.mark.parametrize("integrator", ["gen-alpha", "rk45-index1"])
def test_a_law_reading_a_spring_value_acts_as_a_stiffer_spring(tmp_path, integrator):
    """spring tau = -k (th - 1), the law adds 0.5 tau: J th'' = -1.5 k (th - 1) from th = 0 at
    rest, so th = 1 - cos(w t) with w = sqrt(1.5 k / J).

    References: the single spring of stiffness 1.5 k run with the same settings (the same
    equations, so the same trajectory up to the Newton and Jacobian round-off: 1e-6 rad),
    and the analytic solution within the integrator's global error over 2 s (about 2.5
    periods at tolerance 1e-7: measured 3e-4 rad for gen-alpha, whose per-step control
    accumulates, docs/convergence.md; bound 1e-3 rad of the 2 rad swing). The law's own
    value is half the spring's at every sample (it reads the same state), to round-off."""
    (tmp_path / "law.py").write_text(textwrap.dedent(LAW))
    k = 20.0
    text = SPRING.format(k=k) + READER + '\n[outputs]\nsignals = ["joints.motor.position", ' \
        '"forces.spring.force", "forces.law.force"]\n'
    res = flexsim.load(arm_model(tmp_path, text, integrator=integrator, t_end=2.0)).run(None)
    assert res.status == "ok", res.message
    r = res.results
    w = np.sqrt(1.5 * k / J_ARM)
    th = r.signal("joints.motor.position")
    assert np.abs(th - (1.0 - np.cos(w * r.time))).max() < 1e-3
    single = SPRING.format(k=1.5 * k) + '\n[outputs]\nsignals = ["joints.motor.position"]\n'
    ref = flexsim.load(arm_model(tmp_path, single, integrator=integrator, t_end=2.0,
                                 name="single.toml")).run(None)
    assert np.abs(th - ref.results.signal("joints.motor.position")).max() < 1e-6
    np.testing.assert_allclose(r.signal("forces.law.force"), 0.5 * r.signal("forces.spring.force"),
                               rtol=1e-12, atol=1e-12)


def test_reading_itself_or_a_cycle_is_refused(tmp_path):
    (tmp_path / "law.py").write_text(textwrap.dedent(LAW))
    own = READER.replace('["forces.spring.force"]', '["forces.law.force"]')
    with pytest.raises(ModelFileError, match=r"force element 'law' reads its own value 'forces.law.force'"):
        flexsim.load(arm_model(tmp_path, own))
    cycle = READER + READER.replace("[forces.law]", "[forces.other]").replace(
        '["forces.spring.force"]', '["forces.law.force"]').replace(
        "[forces.law]", "[forces.law]")
    cycle = cycle.replace('inputs = ["forces.spring.force"]', 'inputs = ["forces.other.force"]', 1)
    with pytest.raises(ModelFileError, match=r"in a cycle: (law -> other -> law|other -> law -> other)"):
        flexsim.load(arm_model(tmp_path, cycle, name="cycle.toml"))
