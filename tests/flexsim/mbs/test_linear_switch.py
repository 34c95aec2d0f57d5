"""``ModalBody(second_order=False)``: drops the geometric stiffening only, keeps the kinematics.

The references are the SID terms themselves: fembs adds each geometric load case into Oe.m1 /
Ct.m1 / phi.m1 (fembs_py/geometric/sidterms.py), so removing them must give back the SID
without them exactly; the analytic beam built with ``second_order = False`` is the
softening-only SID by construction.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest

from flexsim.beam.parse import parse_beam_body
from flexsim.mbs import ModalBody


def beam_sid(second_order: bool):
    table = {"type": "beam", "length": 1.0, "material": "steel",
             "section": {"type": "rectangle", "width": 0.04, "height": 0.02},
             "boundary": "clamped-free", "modes": {"bending_xy": [1, 2], "bending_xz": [1]},
             "second_order": second_order}
    return parse_beam_body(table, key="bodies.bar").sid


def with_cases(sid):
    """``sid`` plus one centrifugal, one acceleration and one nodal unit case (fembs' adder)."""
    from fembs_py.geometric.loadcases import LoadCaseSet
    from fembs_py.geometric.sidterms import add_geometric_stiffness
    from fembs_py.sid.model import LoadCase

    rng = np.random.default_rng(5)
    nq = sid.nq

    def sym():
        a = rng.normal(size=(nq, nq))
        return a + a.T

    cases = (LoadCase("centrifugal:w3^2", "centrifugal", sym(), "", 2),
             LoadCase("acceleration:x", "acceleration", sym(), "", 0),
             LoadCase("force:b:x", "node_force", sym(), "b", 0))
    return add_geometric_stiffness(sid, LoadCaseSet(cases, None, (1.0, 1.0, 1.0))), cases


def test_load_cases_are_subtracted_and_kinematic_terms_kept(caplog):
    lin = beam_sid(False)  # softening-only Oe.m1, no Ct.m1, no phi.m1
    sid, cases = with_cases(lin)
    nq = sid.nq
    with caplog.at_level(logging.WARNING, logger="flexsim.mbs.bodies"):
        full = ModalBody("bar", sid, second_order=True)
        body = ModalBody("bar", sid, second_order=False)
    assert not caplog.records
    # second order: the case sits in Oe.m1 column j; linear: it is gone to rounding
    d = (full.Oe1 - body.Oe1).reshape(nq, 6, nq)
    assert np.abs(d[:, 2, :] - cases[0].matrix).max() < 1e-12
    assert np.abs(np.delete(d, 2, axis=1)).max() == 0.0
    assert np.abs(body.Oe1 - lin.Oe.m1.reshape(6 * nq, nq)).max() < 1e-12 * np.abs(lin.Oe.m1).max()
    assert full.Ct1 is not None and body.Ct1 is None
    assert full.frames["b"].Phi1 is not None and body.frames["b"].Phi1 is None
    # kinematic first-order terms (partners of Gr, Ge) are the same with and without
    for name in ("md1", "J1", "Cr1"):
        a, b = getattr(full, name), getattr(body, name)
        assert a is not None and np.array_equal(a, b), name


def test_linear_beam_sid_keeps_its_softening():
    lin = beam_sid(False)
    body = ModalBody("bar", lin, second_order=False)
    assert np.abs(lin.Oe.m1).max() > 0
    assert np.array_equal(body.Oe1, lin.Oe.m1.reshape(6 * lin.nq, lin.nq))


def test_sid_without_load_cases_drops_oe1_with_one_warning(caplog):
    # a SID of unknown origin with stiffening in Oe.m1 (like a FEMBS ASCII file)
    sid = dataclasses.replace(beam_sid(True), provenance={})
    with caplog.at_level(logging.WARNING, logger="flexsim.mbs.bodies"):
        body = ModalBody("blade", sid, second_order=False)
    msgs = [r.getMessage() for r in caplog.records]
    assert len(msgs) == 1 and "'blade'" in msgs[0] and "Oe.m1 and Ct.m1 are dropped" in msgs[0]
    assert body.Oe1 is None and body.Ct1 is None and body.md1 is not None and body.J1 is not None


@pytest.mark.parametrize("second_order", [True, False])
def test_zero_mode_body_records_empty_modal_coordinates(tmp_path, second_order):
    """A modal body with ``modes = []`` records (nt, 0) q/qd; its node signals are 0."""
    from fembs_py.sid.io import write_sid

    import flexsim

    write_sid(tmp_path / "bar.sid.h5", beam_sid(True))
    (tmp_path / "m.toml").write_text(f"""[simulation]
t_end = 0.02
output_step = 0.01
gravity = [0.0, -9.81, 0.0]

[bodies.bar]
type = "modal"
sid = "bar.sid.h5"
modes = []
second_order = {str(second_order).lower()}

[joints.j]
type = "revolute"
body1 = "world"
body2 = "bar"
frame2 = "a"
axis = [0.0, 0.0, 1.0]

[outputs]
signals = ["bodies.bar.node.b.displacement.y"]
""")
    run = flexsim.load(tmp_path / "m.toml").run(tmp_path / "m.h5", plot=False)
    assert run.ok, run.message
    res = flexsim.read_results(run.results_path)
    sig = res.signal("bodies.bar.node.b.displacement.y")
    assert sig.shape == (3,) and np.all(sig == 0.0)
    import h5py

    with h5py.File(run.results_path) as f:
        assert f["bodies/bar/q"].shape == (3, 0)
