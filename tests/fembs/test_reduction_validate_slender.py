"""Free-frame validation of a very slender bar (issue 22 item 3).

A 1 m x 1 mm x 1 mm bar's first w^2 is ~1e-13 of its element-level ones: forming K x
rounds to a relative residual of ~6e-4 for the first mode, which the full-model
eigensolver's fixed 1e-6 tolerance could never reach (40 Krylov steps, ~2 min, then
'did not converge'). Its tolerance now stops at the roundoff floor.
"""

import numpy as np
import pytest

import fembs_py.reduction.full_solver as full_solver
from boxes import box_fe, box_mesh
from fembs_py.errors import ReductionError
from fembs_py.mesh.write import write_mesh
from fembs_py.reduction import ReductionOptions, reduce_model, validate_reduction
from fembs_py.reduction.pipeline import run_reduce
from fembs_py.sid.io import read_sid

E, RHO, SIDE = 210e9, 7850.0, 1e-3


@pytest.fixture(scope="module")
def slender():
    """Structured tet10, 200 cells of 5 mm x 1 mm x 1 mm (10.8k DOFs), free frame."""
    return reduce_model(box_fe((1.0, SIDE, SIDE), (200, 1, 1)), ReductionOptions(modes=10, frame="free"))


def test_free_frame_validation_converges_on_a_1000_to_1_bar(slender):
    rep = validate_reduction(slender)
    # the band tolerance of the reduction (1e-5) plus the floor-limited reference (~1e-6):
    # measured <= 5.7e-5; the contract is 1e-3
    assert np.max(np.abs(rep.frequency_error)) < 1e-4
    # independent reference: Euler-Bernoulli free-free 4.730^2, 1 % (tet10, one element
    # across: +0.02 % measured; shear and rotary inertia ~1e-6 at 1000:1)
    f1 = 4.730041 ** 2 / (2 * np.pi) * np.sqrt(E * SIDE ** 2 / 12 / RHO)
    assert rep.f_full[0] == pytest.approx(f1, rel=0.01)
    # bending deflections at the tip under inertia relief are carried by the modes (3 %:
    # 10 modes, measured -0.65 %); axial force and torsion need FRMs (-100 %, documented)
    err = dict(zip(rep.cases, rep.static_error))
    assert abs(err["tip:fy"]) < 0.03 and abs(err["tip:fz"]) < 0.03


def test_compact_body_still_converges_to_the_strict_tolerance(bar_fe, caplog):
    """On the 40 mm bar the roundoff floor is far below 1e-6: the strict tolerance decides
    (no 'roundoff floor' message), as before."""
    red = reduce_model(bar_fe, ReductionOptions(modes=6, frame="free"))
    with caplog.at_level("INFO", logger="fembs_py.reduction.full_solver"):
        validate_reduction(red)
    assert "roundoff floor" not in caplog.text


def test_a_failing_validation_still_writes_the_sid_marked(tmp_path, monkeypatch):
    """If the full-model eigensolver cannot converge, the SID is written anyway, its
    provenance saying 'not validated' and why, and no validation table."""
    mesh = write_mesh(box_mesh((1.0, SIDE, SIDE), (50, 1, 1)), tmp_path / "slender.inp")

    def fail(self, nev, start=None, **kw):
        raise ReductionError("full-model eigenvalues did not converge (max residual 1.0e+00)")

    monkeypatch.setattr(full_solver.FullSolver, "eigs", fail)
    out = tmp_path / "slender.sid.h5"
    res = run_reduce(mesh, options=ReductionOptions(modes=4), output=out)
    assert res.validation is None
    sid = read_sid(out)
    assert sid.provenance["validation"].startswith("not validated: full-model eigenvalues did not converge")
    assert "frequency_full_hz" not in sid.validation
