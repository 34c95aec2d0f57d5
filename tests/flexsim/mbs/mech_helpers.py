"""Small models and measurements shared by the mechanics and solver tests."""

from __future__ import annotations

import numpy as np

from fembs_py.sid.model import SID, Node, Taylor
from flexsim.mbs import Joint, ModalBody, RigidBody, System
from flexsim.simulate import Settings, simulate

G = 9.81


def rod_pendulum(length=1.0, mass=1.0, angle0=0.1, gravity=G):
    """A uniform slender rod hinged at one end (revolute about z, body x along the rod).

    Returns the system and its small-angle period 2 pi sqrt(I_o / (m g d)), I_o = m L^2 / 3.
    """
    s = System(gravity=[0.0, -gravity, 0.0])
    Jc = mass * length ** 2 / 12.0
    s.add_body(RigidBody("rod", mass, [1e-6 * Jc, Jc, Jc], com=[length / 2, 0, 0]))
    s.add_joint(Joint("pivot", "revolute", "world", "origin", "rod", "origin", axis=[0, 0, 1],
                      position=[angle0 - np.pi / 2]))
    period = 2 * np.pi * np.sqrt((mass * length ** 2 / 3.0) / (mass * gravity * length / 2))
    return s, period


def point_pendulum(length=1.0, mass=1.0, angle0=-1.0):
    """Point mass on a massless rod (tiny inertia), angle measured from +x (horizontal)."""
    s = System(gravity=[0.0, -G, 0.0])
    s.add_body(RigidBody("bob", mass, [1e-6, 1e-6, 1e-6], com=[length, 0, 0]))
    s.add_joint(Joint("pivot", "revolute", "world", "origin", "bob", "origin", axis=[0, 0, 1],
                      position=[angle0]))
    return s


def pendulum_energy(rec, length=1.0, mass=1.0, inertia=1e-6):
    th = np.array([r["joints/pivot/position"][0] for r in rec])
    om = np.array([r["joints/pivot/velocity"][0] for r in rec])
    return 0.5 * om ** 2 * (mass * length ** 2 + inertia) + mass * G * length * np.sin(th)


def rail_slider(mass=1.0, gravity=(0.0, 0.0, 0.0), **joint):
    """A mass ``m`` [kg] on the prismatic joint ``rail`` along world x (``joint``: its
    initial ``position``/``velocity``, ``drive``)."""
    s = System(gravity=gravity)
    s.add_body(RigidBody("m", mass, [1e-3] * 3))
    s.add_joint(Joint("rail", "prismatic", "world", "origin", "m", "origin", axis=[1, 0, 0], **joint))
    return s


def slider_crank(n_modes: int, *, drive=None, position=None, slider_guess=1.2):
    """Planar slider crank of spatial joints (x-y plane, 3 revolutes + 1 prismatic, 3 rows more
    than needed): crank 0.2 m, conrod 1 m, slider guessed at x = ``slider_guess``.

    ``n_modes = 0``: a rigid conrod; else a lumped cantilever clamped at its root on the crank
    pin, its tip on the slider pin, width 0.01 (y) < height 0.03 (z): the first mode bends in
    the plane, the second one out of it. ``drive``/``position``: of the crank joint.
    """
    from lumped import lumped_beam_sid

    z = [0.0, 0.0, 1.0]
    s = System(gravity=[0.0, -G, 0.0])
    s.add_body(RigidBody("crank", 1.0, [1e-3, 1e-3, 1e-3], com=[0.1, 0, 0],
                         frames={"pin": [0.2, 0.0, 0.0]}))
    if n_modes:
        sid = lumped_beam_sid(length=1.0, n_elements=6, width=0.01, height=0.03, n_modes=n_modes,
                              hub_inertia=[1e-4] * 3)
        s.add_body(ModalBody("rod", sid, position=[0.2, 0.0, 0.0]))
    else:
        s.add_body(RigidBody("rod", 1.0, [1e-4, 0.08, 0.08], com=[0.5, 0, 0],
                             position=[0.2, 0.0, 0.0], frames={"tip": [1.0, 0.0, 0.0]}))
    s.add_body(RigidBody("slider", 0.5, [1e-3, 1e-3, 1e-3], position=[slider_guess, 0.0, 0.0]))
    s.add_joint(Joint("crank", "revolute", "world", "origin", "crank", "origin", axis=z,
                      position=position, drive=drive))
    s.add_joint(Joint("pin1", "revolute", "crank", "pin", "rod", "root" if n_modes else "origin", axis=z))
    s.add_joint(Joint("guide", "prismatic", "world", "origin", "slider", "origin", axis=[1, 0, 0]))
    s.add_joint(Joint("pin2", "revolute", "rod", "tip", "slider", "origin", axis=z))
    return s


def run(system, **kw):
    """Simulate and return (stats, list of (t, record))."""
    rec = []
    st = simulate(system, Settings(**kw), lambda t, r: rec.append((t, r)))
    return st, rec


def spring_mass_sid(m_point=2.0, k=800.0, m_base=3.0, node_force_node=True) -> SID:
    """Analytic SID: a rigid base (mass m_base at the origin) carrying a point mass m_point
    at (0.5, 0, 0) that moves along x on a spring k. One mass-normalized mode:
    P = [1/sqrt(m_point), 0, 0] at the point, so Me = 1, Ke = k / m_point, Ct = [sqrt(m_point), 0, 0].
    """
    nq = 1
    c = np.array([0.5, 0.0, 0.0])
    P = np.array([1.0 / np.sqrt(m_point), 0.0, 0.0])
    mass = m_base + m_point
    md0 = m_point * c
    md1 = (m_point * P)[:, None]
    J0 = m_point * (c @ c * np.eye(3) - np.outer(c, c)) + np.diag([0.1, 0.1, 0.1])
    J1 = m_point * (2 * (c @ P) * np.eye(3) - np.outer(c, P) - np.outer(P, c))
    from fembs_py.sid.model import matrix_to_j6, skew

    Cr0 = (m_point * np.cross(c, P))[None, :]
    Gr = (-2 * m_point * skew(c) @ skew(P))
    Oe0 = np.array([[-J1[0, 0] / 2, -J1[1, 1] / 2, -J1[2, 2] / 2, -J1[0, 1], -J1[1, 2], -J1[0, 2]]])
    node = Node("mass", Taylor(c[:, None], nq, P[:, None, None]), Taylor(P[:, None], nq),
                Taylor(np.zeros((3, 1)), nq), Taylor(np.eye(3), nq, np.zeros((3, 3, 1))))
    base = Node("base", Taylor(np.zeros((3, 1)), nq, np.zeros((3, 1, 1))), Taylor(np.zeros((3, 1)), nq),
                Taylor(np.zeros((3, 1)), nq), Taylor(np.eye(3), nq, np.zeros((3, 3, 1))))
    T = Taylor
    return SID(mass=mass, ielastq=("spring",), nodes=(base, node),
               mdCM=T(md0[:, None], nq, md1[:, None, :]), J=T(matrix_to_j6(J0)[:, None], nq,
                                                              matrix_to_j6(J1)[:, None, None]),
               Ct=T((m_point * P)[None, :], nq), Cr=T(Cr0, nq), Me=T(np.eye(1), nq),
               Gr=T(Gr.reshape(3, 3), nq), Ge=T(np.zeros((1, 3)), nq), Oe=T(Oe0, nq),
               ksigma=T(np.zeros((1, 1)), nq), Ke=T(np.array([[k / m_point]]), nq),
               De=T(np.zeros((1, 1)), nq), name="spring_mass")


def fixed_modal(sid, gravity=(0.0, 0.0, 0.0), **body_kw):
    """A modal body clamped to the world at its reference frame."""
    s = System(gravity=gravity)
    s.add_body(ModalBody("body", sid, **body_kw))
    s.add_joint(Joint("clamp", "fixed", "world", "origin", "body", "origin"))
    return s
