"""Scale-free reduction (issue 14 item 1): slender and stubby bodies, millimetre to ten-metre size.

The zero-energy (mechanism) test compares each mode's w^2 with the roundoff floor of the
body's own rigid-body motions in the same model, so it holds for a 1000:1 bar held at one
end (the first mode only ~64x above that floor) as for a cube, in any size.
"""

import numpy as np
import pytest

from boxes import box_fe, box_mesh
from fembs_py.errors import ReductionError
from fembs_py.fe import parse_material
from fembs_py.fe.assembly import assemble
from fembs_py.fe.model import FEModel
from fembs_py.mesh import SolidMesh
from fembs_py.reduction import ReductionOptions, reduce_model
from fembs_py.reduction.craig_bampton import ZERO_ENERGY_FACTOR, rigid_floor
from fembs_py.reduction.reduce import rigid_modes_bar

E, RHO = 210e9, 7850.0  # steel, fembs_py.fe.materials
#: Euler-Bernoulli eigenvalues (beta L)^2 of the first bending mode
BETA2 = {"free": 4.730041 ** 2, "root": 1.875104 ** 2}


def _euler_bernoulli(length, thick, frame):
    """First bending frequency [Hz] of a square-section bar (side ``thick``)."""
    return BETA2[frame] / (2 * np.pi * length ** 2) * np.sqrt(E * thick ** 2 / 12 / RHO)


# (length, side, cells along) for square bars of slenderness 1000:1 .. 100:1, 1 mm .. 10 m long
SLENDER = [(1.0, 1e-3, 100), (10.0, 1e-2, 100), (1e-3, 1e-5, 50), (0.1, 1e-3, 40)]


@pytest.mark.parametrize("frame", ["root", "free"])
@pytest.mark.parametrize("length,side,nx", SLENDER)
def test_slender_bars_reduce_with_their_bending_frequency(length, side, nx, frame):
    """A 1000:1 bar held at one end used to fail as 'zero-energy mode left' (its w^2 is
    ~1e-12 of the largest Ritz value). Now it reduces, and its first frequency matches
    Euler-Bernoulli within 1 % (measured +0.16 % held, +0.02 % free: the tet10 bar,
    one element across, is slightly stiff; shear and rotary inertia are < 1e-5 at 100:1)."""
    fe = box_fe((length, side, side), (nx, 1, 1))
    red = reduce_model(fe, ReductionOptions(modes=2, frame=frame))
    assert red.frequencies[0] == pytest.approx(_euler_bernoulli(length, side, frame), rel=0.01)
    # the two bending directions of a square bar are one double mode (split by the
    # six-tet cube split, which is not symmetric in y and z: measured 2.6e-4)
    assert red.frequencies[1] == pytest.approx(red.frequencies[0], rel=1e-3)


def test_issue_bar_1m_10mm_30mm_held_at_one_end():
    """The issue's 1 m x 10 mm x 30 mm steel bar, held at one end: first mode 8.39 Hz
    (w^2 = 2777, which the old check took for a mechanism); Euler-Bernoulli with the
    weak axis I = b h^3 / 12, h = 10 mm: 8.35 Hz, within 1 %."""
    fe = box_fe((1.0, 0.01, 0.03), (50, 1, 2))
    red = reduce_model(fe, ReductionOptions(modes=3, frame="root"))
    f_eb = BETA2["root"] / (2 * np.pi) * np.sqrt(E * 0.01 ** 2 / 12 / RHO)
    assert red.frequencies[0] == pytest.approx(f_eb, rel=0.01)
    assert red.omega[0] ** 2 == pytest.approx(2777, rel=0.01)


@pytest.mark.parametrize("frame", ["root", "free"])
def test_cube_frequencies_scale_as_one_over_size(frame):
    """Linear elasticity: the same shape at size s has frequencies f(1 m) / s. A 1 mm and a
    10 m cube (same mesh) give f * s equal to 1e-8 (exact similarity; the band tolerance
    CONVERGENCE_RTOL 1e-5 bounds each side's truncation, measured ~1e-12 apart here because
    both reductions take the same scaled steps)."""
    f = {}
    for s in (1e-3, 10.0):
        red = reduce_model(box_fe((s, s, s), (2, 2, 2)), ReductionOptions(modes=6, frame=frame))
        f[s] = red.frequencies * s
    np.testing.assert_allclose(f[1e-3], f[10.0], rtol=1e-8)


def _loose_part_model():
    """A bar held by 'root' and, 10 mm beyond its far end, a cube tied only to 'tip':
    two disconnected parts (the mesh checker refuses that in files; built here directly)."""
    a = box_mesh((1.0, 0.01, 0.03), (50, 1, 2))
    b = box_mesh((0.01, 0.01, 0.01), (2, 2, 2), offset=(1.01, 0.0, 0.0))
    na = a.n_nodes
    pts, tets = np.vstack([a.points, b.points]), np.vstack([a.tets, b.tets + na])
    mesh = SolidMesh(pts, tets, np.zeros(len(tets), int), ("steel",),
                     {"root": a.interfaces["root"], "tip": b.interfaces["root"] + na})
    mat = parse_material("steel")
    lam, mu = (np.full(len(tets), v) for v in mat.lame)
    rho = np.full(len(tets), mat.rho)
    K, m, _ = assemble(pts, tets, lam, mu, rho)
    return FEModel(mesh, (mat,), K, m, lam, mu, rho)


@pytest.mark.parametrize("frame", ["root", "free"])
def test_loose_part_is_still_a_mechanism(frame):
    """The cube tied to 'tip' only is free to move rigidly: six zero-energy modes (held
    frame) or six beyond the body's six rigid ones (free frame); they are refused."""
    with pytest.raises(ReductionError, match=r"zero-energy mode\(s\) left .* a mechanism or a loose part"):
        reduce_model(_loose_part_model(), ReductionOptions(modes=2, frame=frame, n_fixed=30))


def test_rigid_floor_is_far_below_a_cube_and_above_roundoff():
    """The floor is a roundoff measure: ~1e-13 of a cube's first w^2 (measured 1e-13 ..
    1e-14), and it scales like the model's w^2 (1/size^2), so the test is size-free."""
    ratios = []
    for s in (1e-3, 10.0):
        red = reduce_model(box_fe((s, s, s), (2, 2, 2)), ReductionOptions(modes=1, frame="root"))
        fl = rigid_floor(red.K_bar, red.M_bar, rigid_modes_bar(red.coupling, red.fe.mesh.points, red.frame_origin))
        ratios.append(red.omega[0] ** 2 / fl)
    assert all(r > 1e9 * ZERO_ENERGY_FACTOR for r in ratios)
    assert ratios[0] == pytest.approx(ratios[1], rel=0.5)  # same order at both sizes
