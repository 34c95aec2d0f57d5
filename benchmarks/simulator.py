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

Per-step rows of issue 16 (and the index-1 cost per step of issue 15), for this checkout
and, with ``--before REV``, for another commit measured beside it::

    python benchmarks/simulator.py --per-step [--before REV] [--repeat 3]

Each repeat is one process per tree (interleaved, its own numba cache folder per tree,
warmed first): the slider crank example, 10 s at 1e-6 with its output file (``/stats``
cpu_time), case A, and the pendulum benchmark of ``docs/convergence.md`` with
``radau-index1`` at 1e-8 and ``rk45-index1`` at 1e-9; best and worst CPU seconds.

Work-precision against the hand-written ODE of that benchmark (issue 15)::

    python benchmarks/simulator.py --work-precision [--repeat 3]

flexsim's methods and scipy's DOP853 and Radau on ``benchmarks/convergence.py``'s
``PlanarPendulum`` at several rtol: CPU seconds (best of the repeats) and the worst signal's
error against DOP853 at rtol 1e-12, as in ``docs/convergence.md``.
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


#: the per-step cases, run in a child process inside the measured tree (its own sources)
_PER_STEP_CHILD = r"""
import json, sys, time
sys.path.insert(0, "benchmarks")
import flexsim
from flexsim.simulate import Settings, simulate
import simulator as bench
out = {}
m = flexsim.load("examples/slider_crank/model.toml")
m.run(sys.argv[1], plot=False)  # warm: the numba cache loaded
r = m.run(sys.argv[1], plot=False)
out["slider"] = (r.stats.cpu_time, r.stats.steps)
base = dict(t_end=2.0, step=1e-3, output_step=0.01, tolerance=1e-6)
simulate(bench.flexible_pendulum()[0], Settings(integrator="gen-alpha-fixed", **{**base, "t_end": 0.01}))
st = simulate(bench.flexible_pendulum()[0], Settings(integrator="gen-alpha-fixed", **base))
out["caseA"] = (st.cpu_time, st.steps)
p = flexsim.load("benchmarks/convergence/pendulum.toml")
for meth, tol in (("radau-index1", 1e-8), ("rk45-index1", 1e-9)):
    p.run(None, integrator=meth, tolerance=1e-3)
    r = p.run(None, integrator=meth, tolerance=tol)
    out[meth] = (r.stats.cpu_time, r.stats.steps)
print(json.dumps(out))
"""

PER_STEP_ROWS = (("slider", "slider crank example, 10 s at 1e-6, output included (`/stats` cpu_time)"),
                 ("caseA", "case A: 14-mode flexible pendulum, gen-alpha h = 1e-3, 2 s"),
                 ("radau-index1", "pendulum benchmark, `radau-index1` at 1e-8 (0.5 s)"),
                 ("rk45-index1", "pendulum benchmark, `rk45-index1` at 1e-9 (0.5 s)"))


def per_step(before: str | None, repeat: int, work: Path, tree: Path | None = None) -> list[str]:
    """Markdown lines: the per-step rows for this checkout (or ``tree``, e.g. an export of
    it that editing the checkout cannot disturb) and ``before`` (module docstring)."""
    import json

    from startup import _child, export, machine

    trees = {"after": tree or Path(__file__).resolve().parents[1]}
    if before:
        trees = {f"before ({before})": export(before, work / "before"), **trees}
    runs: dict[str, list[dict]] = {k: [] for k in trees}
    caches = {name: work / f"numba-cache-{i}" for i, name in enumerate(trees)}
    for name, tree in trees.items():  # fill each tree's numba cache once (compiles)
        _child(["-c", _PER_STEP_CHILD, str(work / "warm.h5")], tree, caches[name])
    for _ in range(repeat):
        for name, tree in trees.items():
            _, _, text = _child(["-c", _PER_STEP_CHILD, str(work / "r.h5")], tree, caches[name])
            runs[name].append(json.loads(text.strip().splitlines()[-1]))
    lines = [f"Machine: {machine()}", "",
             "| what | " + " | ".join(trees) + " |", "|---|" + "---|" * len(trees)]
    for key, label in PER_STEP_ROWS:
        cells = []
        for name in trees:
            cpus = [r[key][0] for r in runs[name]]
            steps = runs[name][0][key][1]
            cells.append(f"{min(cpus):.3f}-{max(cpus):.3f} CPU-s, {steps} steps, "
                         f"{1e3 * min(cpus) / steps:.3f} ms/step")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def work_precision(repeat: int) -> list[str]:
    """Markdown lines: the work-precision table (module docstring)."""
    from scipy.integrate import solve_ivp

    import convergence as conv
    import flexsim

    spec, ode = conv.load()
    times, sig, _ = conv.reference(ode, spec)
    model = flexsim.load(conv.MODEL)
    n = ode.nq
    size = np.concatenate([[1.0], np.full(n, 1e-6), [10.0], np.full(n, 2e-3)])
    y0 = np.zeros(2 * n + 2)

    class Out:  # the fields conv.errors reads
        ok = True

    def scipy_row(method, rtol):
        best = None
        for _ in range(repeat):
            c0 = time.process_time()
            sol = solve_ivp(ode.rhs, (0.0, spec.simulation.t_end), y0, method=method, rtol=rtol,
                            atol=rtol * size, t_eval=times)
            cpu = time.process_time() - c0
            best = cpu if best is None else min(best, cpu)
        out = Out()
        out.time = times
        out.signals = {conv.SIGNALS[0]: sol.y[0], conv.SIGNALS[1]: sol.y[1 + n],
                       conv.SIGNALS[2]: sol.y[1]}
        return best, f"- / {sol.nfev}", max(conv.errors(times, sig, out).values())

    def flexsim_row(method, rtol):
        model.run(None, integrator=method, tolerance=1e-3)  # warm
        best, res = None, None
        for _ in range(repeat):
            r = model.run(None, integrator=method, tolerance=rtol)
            if best is None or r.stats.cpu_time < best:
                best, res = r.stats.cpu_time, r
        out = Out()
        out.time = np.asarray(res.results.time)
        out.signals = {k: np.asarray(res.results.signals[k]) for k in conv.SIGNALS}
        return best, f"{res.stats.steps} / {res.stats.function_evaluations}", max(conv.errors(times, sig, out).values())

    half = (1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8)
    lines = ["| solver | rtol | CPU [s] | steps / right sides | worst error |", "|---|---|---|---|---|"]
    rows = []  # (label, rtol, cpu, error)
    for label, fn, method, tols in (
            ("scipy DOP853 (hand-written ODE)", scipy_row, "DOP853", (1e-4, 1e-6, 1e-7, 3e-8, 1e-8, 1e-9, 1e-10)),
            ("scipy Radau (hand-written ODE)", scipy_row, "Radau", (1e-4, 1e-6, 1e-8)),
            ("flexsim `radau-index1`", flexsim_row, "radau-index1", half),
            ("flexsim `rk45-index1`", flexsim_row, "rk45-index1", (1e-6, 1e-8, 1e-9)),
            ("flexsim `gen-alpha`", flexsim_row, "gen-alpha", (1e-6, 1e-8))):
        for tol in tols:
            cpu, steps, err = fn(method, tol)
            rows.append((label, tol, cpu, err))
            lines.append(f"| {label} | {tol:.0e} | {cpu:.2f} | {steps} | {err:.1e} |")
            print(lines[-1], flush=True)
    lines += ["", *error_level_table(rows)]
    print("\n".join(lines[-9:]), flush=True)
    return lines


def error_level_table(rows) -> list[str]:
    """Markdown lines: per error level 1e-3 .. 1e-7 the cheapest run of DOP853 and of any
    flexsim method with a worst error at most that level, and their CPU ratio (``rows``:
    ``(label, rtol, cpu, error)``)."""
    def cheapest(prefix, level):
        ok = [r for r in rows if r[0].startswith(prefix) and r[3] <= level]
        return min(ok, key=lambda r: r[2]) if ok else None

    out = ["| error level | DOP853: rtol, CPU [s] | flexsim's cheapest: method, tol, CPU [s] | DOP853 / flexsim CPU |",
           "|---|---|---|---|"]
    for level in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        d, f = cheapest("scipy DOP853", level), cheapest("flexsim", level)
        ds = f"{d[1]:.0e}, {d[2]:.2f}" if d else "not reached"
        fs = f"{f[0].split('`')[1]}, {f[1]:.0e}, {f[2]:.2f}" if f else "not reached"
        ratio = f"{d[2] / f[2]:.2f}" if d and f else "-"
        out.append(f"| {level:.0e} | {ds} | {fs} | {ratio} |")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.5 s instead of 2 s, one repeat")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true", help="profile case A")
    ap.add_argument("--out", help="also write the markdown table to this file")
    ap.add_argument("--per-step", action="store_true",
                    help="only the per-step rows of issue 16 (this checkout and --before)")
    ap.add_argument("--before", help="with --per-step: git revision measured beside this checkout")
    ap.add_argument("--tree", type=Path, help="with --per-step: measure this tree instead of the "
                    "checkout (a `git archive` export: editing the checkout cannot disturb it)")
    ap.add_argument("--work-precision", action="store_true",
                    help="only the work-precision table against the hand-written ODE (issue 15)")
    args = ap.parse_args(argv)
    if args.per_step or args.work_precision:
        import tempfile

        with tempfile.TemporaryDirectory(prefix="flexsim-bench-") as work:
            lines = (per_step(args.before, args.repeat, Path(work), args.tree) if args.per_step
                     else work_precision(args.repeat))
        print("\n".join(lines))
        if args.out:
            with open(args.out, "w") as fh:
                fh.write("\n".join(lines) + "\n")
        return 0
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
