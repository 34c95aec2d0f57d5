"""Helpers of the report tests: synthetic results of a known motion (no simulator run), and
reading a report page back (the 3D view's JSON, the figures' JSON).

The model has a rigid box on a revolute joint, an analytic beam (exact surface modes) and the
engine example's FE piston rod (a ``fembs reduce`` SID with its surface mesh and validation
table). The results are written with the results writer itself: every body turns about z at
``OMEGA`` and the modal coordinates follow known functions of time, so the page's arrays can be
checked value by value against what was written.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
ENGINE_SID = ROOT / "examples" / "engine" / "piston_rod.sid.h5"

OMEGA = 3.0      # rad/s of every body's rotation about z
N_SAMPLES = 21   # t = 0 .. 0.2 s

MODEL = """
[simulation]
t_end = 0.2
output_step = 0.01
gravity = [0.0, -9.81, 0.0]

[bodies.crank]
type = "rigid"
mass = 1.0
inertia = [0.01, 0.01, 0.02]
shape = { type = "box", size = [0.3, 0.3, 0.05], center = [0.1, 0, 0] }

[bodies.blade]
type = "beam"
length = 1.0
material = "steel"
section = { type = "rectangle", width = 0.02, height = 0.01 }
boundary = "clamped-free"
modes = { bending_xz = [1, 2] }

[bodies.rod]
type = "modal"
sid = "rod.sid.h5"

[joints.j1]
type = "revolute"
body1 = "world"
frame1 = "origin"
body2 = "crank"
frame2 = "origin"
axis = [0, 0, 1]

[outputs]
signals = ["joints.j1.position", "bodies.rod.q.1"]
"""

BODIES = ("crank", "blade", "rod")


def rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def motion(name: str, t: float) -> dict[str, np.ndarray]:
    """The recorded state of body ``name`` at time ``t`` [s]."""
    i = BODIES.index(name)
    out = {"position": np.array([0.5 * i, 0.1 * t, 0.0]), "rotation": rotation_z(OMEGA * t * (i + 1))}
    if name == "blade":
        out["q"] = np.array([0.01 * np.sin(30 * t), 0.002 * np.cos(30 * t)])
    if name == "rod":
        out["q"] = np.array([1e-3 * np.sin(20 * t), 1e-4, -2e-4 * t])
    return out


def write_results(directory: Path, *, fail_after: int | None = None) -> Path:
    """Results of :data:`MODEL` in ``directory``; ``fail_after`` samples then a failed run."""
    import flexsim
    from flexsim.results import ResultsWriter

    if not ENGINE_SID.is_file():
        pytest.fail(f"{ENGINE_SID} is missing: the report tests use the engine example's SID")
    shutil.copy(ENGINE_SID, directory / "rod.sid.h5")
    (directory / "model.toml").write_text(MODEL)
    model = flexsim.load(directory / "model.toml")
    path = directory / "model.results.h5"
    writer = ResultsWriter(path, model.spec)
    times = np.linspace(0.0, 0.2, N_SAMPLES)
    if fail_after is not None:
        times = times[:fail_after]
    for t in times:
        rec = {}
        for name in BODIES:
            for key, value in motion(name, t).items():
                rec[f"bodies/{name}/{key}"] = value
        rec["joints/j1/position"] = [OMEGA * t]
        rec["joints/j1/velocity"] = [OMEGA]
        rec["joints/j1/reaction"] = [1.0, 2.0, 3.0, 0.1 * t, 0.2 * t, 0.3 * t]
        writer.append(float(t), rec)
    if fail_after is None:
        writer.close({"status": "ok", "message": "reached t = 0.2 s", "t_reached": 0.2, "steps": 20,
                      "integrator": "gen-alpha", "cpu_time": 0.5})
    else:
        when = f"{times[-1]:.6g}" if len(times) else "0"
        writer.close(status="failed", message=f"at t = {when} s: Newton iteration diverged")
    return path


def decode(text: str, dtype: str = "<f4") -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype=dtype)


def scene_data(page: Path) -> dict:
    html = page.read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="flexsim-scene-data">(.*?)</script>', html, re.S)
    assert m, f"{page}: no 3D view data"
    return json.loads(m.group(1).replace("<\\/", "</"))


def figures(page: Path) -> list[dict]:
    html = page.read_text(encoding="utf-8")
    return [json.loads(m.replace("<\\/", "</")) for m in
            re.findall(r'<script type="application/json" class="flexsim-figure"[^>]*>(.*?)</script>', html, re.S)]


def typed(value: dict) -> np.ndarray:
    """A plotly typed array ``{"dtype", "bdata"}`` as numpy."""
    return decode(value["bdata"], "<" + value["dtype"])
