"""The compiled constraint, coordinate, reaction, retraction and dense-output kernels against
their NumPy references (same arithmetic: agreement to rounding, 1e-12)."""

from __future__ import annotations

import numpy as np
import pytest

from flexsim.functions import ConstantSpeed
from flexsim.mbs import Joint, ModalBody, RigidBody, System
from lumped import lumped_beam_sid
from flexsim.mbs.rotation import axis_angle
from flexsim.solvers.dense import hermite_state, hermite_state_numpy

TYPES = ["revolute", "prismatic", "cylindrical", "universal", "spherical", "fixed", "planar",
         "screw"]


def _system(jtype: str, driven: bool) -> System:
    s = System(gravity=[0.0, -9.81, 0.0])
    sid = lumped_beam_sid(n_elements=4, n_modes=3, hub_inertia=[0.01] * 3)
    s.add_body(ModalBody("a", sid, position=[0.1, 0.2, 0.3], rotation=axis_angle([1, 1, 0], 0.4),
                         q0=[0.01, -0.02, 0.005]))
    s.add_body(RigidBody("b", 2.0, [0.2, 0.2, 0.1], position=[0.5, -0.1, 0.2],
                         rotation=axis_angle([0, 1, 1], -0.6), frames={"g": ([0.0, 0.2, 0.1], None)}))
    kw = {}
    if jtype in ("revolute", "prismatic", "cylindrical", "universal", "planar", "screw"):
        kw["axis"] = [0.0, 0.6, 0.8]
    if jtype == "screw":  # the screw rows come from their own kernel (screw_rows)
        kw["parameters"] = {"pitch": 0.05}
    if jtype == "universal":
        kw["axis2"] = [1.0, 0.0, 0.0]
    if driven:
        kw["drive"] = ConstantSpeed(0.7)
    s.add_joint(Joint("j", jtype, "a", "tip", "b", "g", **kw))
    s.add_joint(Joint("w", "revolute", "world", "origin", "a", "n1", axis=[0, 0, 1]))
    return s


@pytest.mark.parametrize("jtype,driven", [(t, False) for t in TYPES]
                         + [("revolute", True), ("prismatic", True), ("screw", True)])
def test_constraints_and_reactions_match_the_numpy_reference(jtype, driven):
    s = _system(jtype, driven)
    s.finalize()
    rng = np.random.default_rng(3)
    c = s.initial_config().retract(0.1 * rng.normal(size=s.nv), s.layout)
    u = rng.normal(size=s.nv)
    for with_u in (True, False):
        ev = s.evaluate(0.37, c, u if with_u else None)
        fast = ev.constraints(full=True)
        ref = ev.constraints_numpy(full=True)
        for a, b in zip(fast, ref):
            if b is None:
                assert a is None
            else:
                np.testing.assert_allclose(a, b, atol=1e-12, rtol=0)
    lam = rng.normal(size=s.nrows)
    s.compiled = False
    slow = s.record(0.37, c, u, lam)
    s.compiled = True
    fast = s.record(0.37, c, u, lam)
    for key, val in slow.items():
        np.testing.assert_allclose(fast[key], val, atol=1e-12, rtol=0, err_msg=key)


def test_retract_and_hermite_match_the_numpy_reference():
    s = _system("revolute", False)
    s.finalize()
    rng = np.random.default_rng(5)
    c = s.initial_config()
    d = rng.normal(size=s.nv)
    d[3:6] *= 1e-7  # the small-angle branch of one body
    a, b = c.retract(d, s.layout), c.retract_numpy(d, s.layout)
    for x, y in ((a.x, b.x), (a.R, b.R), (a.q, b.q)):
        np.testing.assert_allclose(x, y, atol=1e-14, rtol=0)
    u0, u1, a0, a1, D = (rng.normal(size=s.nv) for _ in range(5))
    ca, ua = hermite_state(c, u0, a0, u1, a1, D, 0.01, 0.3, s.layout)
    cb, ub = hermite_state_numpy(c, u0, a0, u1, a1, D, 0.01, 0.3, s.layout)
    np.testing.assert_allclose(ua, ub, atol=1e-12, rtol=0)
    np.testing.assert_allclose(ca.R, cb.R, atol=1e-12, rtol=0)
    # end points: s = 1 reproduces c0 (+) D and u1
    c1, u = hermite_state(c, u0, a0, u1, a1, D, 0.01, 1.0, s.layout)
    np.testing.assert_allclose(c1.R, c.retract(D, s.layout).R, atol=1e-12)
    np.testing.assert_allclose(u, u1, atol=1e-12)


def test_inner_helpers_are_compiled_for_compiled_callers_only():
    """A helper marked ``inner`` (no CPython entry point) refuses a call from Python with a
    TypeError naming it, instead of jumping to a missing entry point; its compiled callers
    and its ``py_func`` give the same cross product."""
    from flexsim.mbs import kernels

    a, b = np.array([0.3, -1.2, 2.0]), np.array([1.5, 0.25, -0.7])
    with pytest.raises(TypeError, match=r"flexsim\.mbs\.kernels\._cross is compiled for calls from compiled"):
        kernels._cross(a, b)
    np.testing.assert_array_equal(kernels._cross.py_func(a, b), np.cross(a, b))
    # retract calls expm3 (inner) from compiled code: a quarter turn about z
    x, R, q = np.zeros((1, 3)), np.eye(3)[None].copy(), np.zeros(0)
    delta = np.array([0.0, 0.0, 0.0, 0.0, 0.0, np.pi / 2])
    _, Rn, _ = kernels.retract(x, R, q, delta, np.array([0]), np.array([0]), np.array([0]))
    np.testing.assert_allclose(Rn[0] @ np.array([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-15)
