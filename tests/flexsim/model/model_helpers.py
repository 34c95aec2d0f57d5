"""Helpers of the model-file tests: model texts (a pendulum, a beam blade) in a temporary
directory, a small SID file.

Not a conftest.py: several test directories import helpers by module name, and
two modules both called ``conftest`` would shadow each other.
"""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fembs_py.sid.model import SID, Node, Taylor, matrix_to_j6, skew

#: A valid rigid pendulum; tests edit it by string replacement or by appending tables.
PENDULUM = textwrap.dedent("""\
    [simulation]
    t_end = 1.0
    gravity = [0.0, -9.81, 0.0]

    [bodies.bob]
    type = "rigid"
    mass = 2.0
    inertia = [1e-3, 1e-3, 1e-3]
    position = [1.0, 0.0, 0.0]
    frames = { pivot = { position = [-1.0, 0.0, 0.0] } }

    [joints.pin]
    type = "revolute"
    body1 = "world"
    frame1 = "origin"
    body2 = "bob"
    frame2 = "pivot"
    axis = [0.0, 0.0, 1.0]
    """)


#: A valid 1 m steel blade (beam body) alone; tests append keys to its body table (the text
#: ends inside ``[bodies.blade]``) or replace a line.
BLADE = textwrap.dedent("""\
    [simulation]
    t_end = 1.0
    [bodies.blade]
    type = "beam"
    length = 1.0
    material = "steel"
    section = { type = "rectangle", width = 0.02, height = 0.01 }
    """)


def point_mass_sid(nq: int = 3, seed: int = 1) -> SID:
    """A small consistent SID of 5 point masses on a line with ``nq`` random mode shapes.

    Enough structure for the loader (nodes, phi, mode restriction, damping);
    the mechanics tests use their own references.
    """
    rng = np.random.default_rng(seed)
    m = np.full(5, 0.2)  # kg
    c = np.zeros((5, 3))
    c[:, 0] = np.linspace(0.0, 1.0, 5)  # m
    P = rng.normal(0.0, 0.01, (nq, 5, 3))  # m per unit q
    me = np.einsum("a,kax,lax->kl", m, P, P)
    ke = np.diag(np.arange(1, nq + 1) * 1e3)
    j0 = np.einsum("a,aij->ij", m, np.einsum("ai,ai->a", c, c)[:, None, None] * np.eye(3)
                   - np.einsum("ai,aj->aij", c, c))
    nodes = []
    for i in (0, 2, 4):
        phi0 = P[:, i, :].T
        psi0 = np.zeros((3, nq))
        nodes.append(Node(f"n{i}", Taylor(c[i][:, None], nq, phi0[:, None, :], name="origin"),
                          Taylor(phi0, nq, name="phi"), Taylor(psi0, nq, name="psi"),
                          Taylor(np.eye(3), nq, skew(psi0.T).transpose(1, 2, 0), name="AP")))
    z = lambda r, k: Taylor(np.zeros((r, k)), nq)  # noqa: E731
    return SID(m.sum(), tuple(f"mode {k + 1}" for k in range(nq)), tuple(nodes),
               mdCM=Taylor((m[:, None] * c).sum(0)[:, None], nq), J=Taylor(matrix_to_j6(j0)[:, None], nq),
               Ct=Taylor(np.einsum("a,kai->ki", m, P), nq), Cr=z(nq, 3), Me=Taylor(me, nq, structure=2),
               Gr=z(3, 3 * nq), Ge=z(nq, 3 * nq), Oe=z(nq, 6), ksigma=z(nq, 1),
               Ke=Taylor(ke, nq, structure=2), De=Taylor(0.01 * ke, nq, structure=2), name="rod")


@pytest.fixture
def sid_file(tmp_path) -> Path:
    """A 3-mode ``rod.sid.h5`` in the test's temporary directory."""
    from fembs_py.sid.io import write_sid

    path = tmp_path / "rod.sid.h5"
    write_sid(path, point_mass_sid())
    return path


@pytest.fixture
def write_model(tmp_path):
    """``write_model(text, name="model.toml") -> Path``."""

    def write(text: str, name: str = "model.toml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text))
        return path

    return write


def error_pattern(path: Path, key: str | None, fragment: str) -> str:
    """Regex for a ModelFileError message naming ``path``, ``[key]`` and containing ``fragment``."""
    head = re.escape(str(path))
    if key is not None:
        head += r" \[" + re.escape(key) + r"\]"
    return head + r":.*" + fragment
