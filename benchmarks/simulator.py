"""Speed of the simulator core (not a test): CPU time per step and per simulated second.

Cases
-----
A. A 1 m steel bar (20 mm x 20 mm, lumped-mass SID with the 14 lowest modes, up to
   1.9 kHz, 2 % modal damping) swinging as a pendulum on a revolute joint under gravity, 2 s, gen-alpha
   with the fixed step 1e-3 s (the issue's target: < 0.3 ms per step), with the tip
   deflection compared against a run at half the step (convergence).
B. Case A with the adaptive gen-alpha (tolerance 1e-6) and the other integrators.
C. Rigid slider crank, crank at 2 pi rad/s, 10 s, adaptive gen-alpha at 1e-6.
D. ``examples/slider_crank/model.toml`` (two beams, Coulomb friction; the paper's scene)
   when the examples are present, without results output.

Run ``python benchmarks/simulator.py [--quick] [--profile] [--out FILE.md]``. Each case
runs ``--repeat`` times (default 3); the table gives the fastest run, because the
machine is shared and slower repeats measure the neighbours.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import platform
import pstats
import sys
import time
from pathlib import Path

import numpy as np

from flexsim.functions import ConstantSpeed
from flexsim.mbs import Joint, ModalBody, RigidBody, System
from flexsim.simulate import Settings, simulate

# the lumped-mass beam SID is a test fixture (tests/flexsim/mbs/lumped.py), not product code
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "flexsim" / "mbs"))
from lumped import lumped_beam_sid  # noqa: E402


def flexible_pendulum():
    sid = lumped_beam_sid(length=1.0, n_elements=12, width=0.02, height=0.02, n_modes=14)
    s = System(gravity=[0, -9.81, 0])
    # 2 % modal damping (a typical steel structure): the modes above ~100 Hz that the
    # release excites die out, so the tip deflection can converge at h = 1e-3.
    s.add_body(ModalBody("bar", sid, damping=np.full(sid.nq, 0.02)))
    s.add_joint(Joint("pivot", "revolute", "world", "origin", "bar", "root", axis=[0, 0, 1]))
    return s, sid


def slider_crank():
    s = System(gravity=[0, -9.81, 0])
    s.add_body(RigidBody("crank", 0.5, [1e-4, 1e-3, 1e-3], com=[0.05, 0, 0], frames={"b": [0.1, 0, 0]}))
    s.add_body(RigidBody("conrod", 1.0, [1e-4, 0.0075, 0.0075], com=[0.15, 0, 0], position=[0.1, 0, 0],
                         frames={"b": [0.3, 0, 0]}))
    s.add_body(RigidBody("slider", 2.0, [1e-3] * 3, position=[0.4, 0, 0]))
    s.add_joint(Joint("drive", "revolute", "world", "origin", "crank", "origin", axis=[0, 0, 1],
                      drive=ConstantSpeed(2 * np.pi, 0.3)))
    s.add_joint(Joint("pin", "revolute", "crank", "b", "conrod", "origin", axis=[0, 0, 1]))
    s.add_joint(Joint("wrist", "revolute", "conrod", "b", "slider", "origin", axis=[0, 0, 1]))
    s.add_joint(Joint("slide", "prismatic", "world", "origin", "slider", "origin", axis=[1, 0, 0]))
    return s


def timed(make, settings, repeat):
    best = None
    for _ in range(repeat):
        system = make()
        system = system[0] if isinstance(system, tuple) else system
        rec = []
        st = simulate(system, settings, lambda t, r: rec.append(r))
        if best is None or st.cpu_time < best[0].cpu_time:
            best = (st, rec)
    return best


def tip(rec, sid):
    q = rec[-1]["bodies/bar/q"]
    return sid.node("tip").phi.m0 @ q


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.5 s instead of 2 s, one repeat")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true", help="profile case A")
    ap.add_argument("--out", help="also write the markdown table to this file")
    args = ap.parse_args(argv)
    t_end = 0.5 if args.quick else 2.0
    repeat = 1 if args.quick else args.repeat
    sid = flexible_pendulum()[1]
    # warm-up: numba compiles or loads the body kernel once
    simulate(flexible_pendulum()[0], Settings(t_end=0.01, integrator="gen-alpha-fixed", output_step=0.01))
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(line.split(":", 1)[1].strip() for line in fh if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    lines = [f"Machine: {cpu}, {os.cpu_count()} cores, {platform.system()} "
             f"{platform.release()}, Python {platform.python_version()}; {time.strftime('%Y-%m-%d %H:%M')}",
             "", "| case | integrator | steps | rejected | Newton it. | CPU s | ms/step | CPU s per sim. s | result |",
             "|---|---|---|---|---|---|---|---|---|"]

    def row(case, st, result):
        ms = 1e3 * st.cpu_time / max(st.steps, 1)
        lines.append(f"| {case} | {st.integrator} | {st.steps} | {st.rejected_steps} | {st.newton_iterations} | "
                     f"{st.cpu_time:.3f} | {ms:.3f} | {st.cpu_time / st.t_reached:.3f} | {result} |")
        print(lines[-1], flush=True)

    base = dict(t_end=t_end, step=1e-3, output_step=0.01, tolerance=1e-6)
    st, rec = timed(flexible_pendulum, Settings(integrator="gen-alpha-fixed", **base), repeat)
    tipA = tip(rec, sid)
    st2, rec2 = timed(flexible_pendulum, Settings(integrator="gen-alpha-fixed", **{**base, "step": 5e-4}), 1)
    tipB = tip(rec2, sid)
    row("A flexible pendulum, h = 1e-3", st, f"tip y = {tipA[1]:.6e} m")
    row("A with h = 5e-4 (convergence)", st2, f"tip y = {tipB[1]:.6e} m, diff {abs(tipA[1] - tipB[1]):.1e} m")
    for integ in ("gen-alpha", "radau-index1", "bdf-index1", "rk45-index1"):
        if integ in ("rk45-index1", "bdf-index1") and not args.quick:
            # explicit RK is bound by the 1.9 kHz modes, scipy's BDF by its order/step heuristics
            settings = Settings(integrator=integ, **{**base, "t_end": 0.2 if integ == "rk45-index1" else 0.5})
        else:
            settings = Settings(integrator=integ, **base)
        st3, rec3 = timed(flexible_pendulum, settings, 1)
        row(f"B flexible pendulum, {settings.t_end} s", st3, f"{st3.status}; tip y = {tip(rec3, sid)[1]:.6e} m")
    st4, rec4 = timed(slider_crank, Settings(integrator="gen-alpha", t_end=2.0 if args.quick else 10.0,
                                             step=1e-3, output_step=0.01, tolerance=1e-6), repeat)
    row("C rigid slider crank", st4, f"slider x(end) = {rec4[-1]['bodies/slider/position'][0]:.6f} m")
    scene = Path(__file__).resolve().parents[1] / "examples" / "slider_crank" / "model.toml"
    if scene.exists():  # the paper's scene (two beams, friction), if the examples are there
        import dataclasses

        import flexsim
        from flexsim.build import build_system

        spec = flexsim.load(scene).spec
        sim = spec.simulation if not args.quick else dataclasses.replace(spec.simulation, t_end=2.0)
        best = None
        for _ in range(repeat):
            st5 = simulate(build_system(spec), sim)
            best = st5 if best is None or st5.cpu_time < best.cpu_time else best
        row("D examples/slider_crank (no output)", best, f"{best.status}; paper: 0.671 s for 10 s")
    if args.profile:
        pr = cProfile.Profile()
        system = flexible_pendulum()[0]
        pr.enable()
        simulate(system, Settings(integrator="gen-alpha-fixed", **{**base, "t_end": 0.5}))
        pr.disable()
        buf = io.StringIO()
        pstats.Stats(pr, stream=buf).sort_stats("tottime").print_stats(15)
        lines += ["", "Profile of case A (0.5 s), by own time:", "```", buf.getvalue().strip(), "```"]
        print("\n".join(lines[-4:]))
    if args.out:
        with open(args.out, "w") as fh:
            fh.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
