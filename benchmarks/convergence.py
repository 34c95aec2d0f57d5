"""Convergence benchmark (issue 15): every adaptive integrator against an independent
reference on a small-deflection scene, tolerance 1e-3 ... 1e-10.

Scene: ``benchmarks/convergence/pendulum.toml``, a stiff steel rod released from the
horizontal as a pendulum; its bending coordinate stays below 1e-6 m. Reference: the
same equations written here by hand in minimal coordinates ``(theta, q)`` -- the planar
restriction of the floating-frame body equations of docs/theory-simulator.md section 2
with the SID terms of the rod -- solved by scipy's DOP853 at rtol 1e-12. flexsim instead
integrates absolute body coordinates with a revolute-joint constraint (index-1 form or the
index-3 gen-alpha), so it shares only the SID data with the reference.
``tests/flexsim/solvers/test_convergence_benchmark.py`` checks that both right-hand sides
agree at random states.

Usage::

    python benchmarks/convergence.py [--quick] [--out docs]
    python benchmarks/convergence.py --methods gen-alpha --rows-out a.json   # a part, then
    python benchmarks/convergence.py --from-rows a.json b.json                # the docs

writes ``docs/convergence.md`` (table) and ``docs/figures/convergence-pendulum.png``
(chart). ``--quick``: three tolerances, two methods (a smoke run).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
MODEL = HERE / "convergence" / "pendulum.toml"
SIGNALS = ("joints.pivot.position", "joints.pivot.velocity", "bodies.rod.q.1")
TOLERANCES = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
METHODS = ("radau-index1", "rk45-index1", "bdf-index1", "gen-alpha", "ida")


@dataclass(frozen=True)
class PlanarPendulum:
    """The rod's equations in minimal coordinates, written from the SID terms.

    State ``y = [theta, q (nq), theta', q' (nq)]``: rotation angle [rad] of the body frame
    about the world z axis (the pivot at the body origin, fixed), modal coordinates.
    With ``w = (0, 0, theta')``, ``g_b = R(theta)^T g`` and every SID term taken at q
    (``T(q) = T.m0 + T.m1 q``; linear theory: no ``Ct.m1``), the z row of the rotation
    equation and the elastic equations are::

        J_zz(q) theta'' + Cr_z(q) . q'' = (md(q) x g_b)_z - theta' sum_k q'_k Gr_k[z, z]
        Cr_z(q) theta'' + Me q''        = Ct g_b - theta' sum_k q'_k Ge_k[:, z]
                                          - Oe(q)[:, w3^2] theta'^2 - Ke q - De q' - ksigma

    (the gyroscopic ``w~ J w`` has no z part for ``w`` along z; the pivot's reaction acts
    at the body origin and has no moment about it).
    """

    nq: int
    g: np.ndarray
    md0: np.ndarray
    md1: np.ndarray
    jzz0: float
    jzz1: np.ndarray
    cr0: np.ndarray
    cr1: np.ndarray
    ct0: np.ndarray
    oe0: np.ndarray
    oe1: np.ndarray
    grzz: np.ndarray
    gez: np.ndarray
    Me: np.ndarray
    Ke: np.ndarray
    De: np.ndarray
    ksigma: np.ndarray

    @classmethod
    def from_sid(cls, sid, gravity) -> "PlanarPendulum":
        nq = sid.nq

        def m1(t, shape):
            return np.zeros(shape) if t.m1 is None else np.asarray(t.m1, dtype=float)

        md1 = m1(sid.mdCM, (3, 1, nq))[:, 0, :]
        j1 = m1(sid.J, (6, 1, nq))[:, 0, :]        # SID 6-vector [J11 J22 J33 J12 J13 J23]
        cr1 = m1(sid.Cr, (nq, 3, nq))
        oe1 = m1(sid.Oe, (nq, 6, nq))              # columns [w1^2 w2^2 w3^2 w1w2 w2w3 w1w3]
        return cls(nq=nq, g=np.asarray(gravity, dtype=float),
                   md0=np.asarray(sid.mdCM.m0, dtype=float)[:, 0], md1=md1,
                   jzz0=float(sid.J.m0[2, 0]), jzz1=j1[2].copy(),
                   cr0=np.asarray(sid.Cr.m0, dtype=float)[:, 2].copy(), cr1=cr1[:, 2, :].copy(),
                   ct0=np.asarray(sid.Ct.m0, dtype=float),
                   oe0=np.asarray(sid.Oe.m0, dtype=float)[:, 2].copy(), oe1=oe1[:, 2, :].copy(),
                   grzz=sid.gr_blocks()[:, 2, 2].copy(), gez=sid.ge_blocks()[:, :, 2].copy(),
                   Me=np.asarray(sid.Me.m0, dtype=float), Ke=np.asarray(sid.Ke.m0, dtype=float),
                   De=np.asarray(sid.De.m0, dtype=float),
                   ksigma=np.asarray(sid.ksigma.m0, dtype=float)[:, 0])

    def accelerations(self, y: np.ndarray) -> np.ndarray:
        """``[theta'', q'']`` [rad/s^2, 1/s^2] at the state ``y``."""
        n = self.nq
        th, q, thd, qd = y[0], y[1:1 + n], y[1 + n], y[2 + n:]
        c, s = math.cos(th), math.sin(th)
        gb = np.array([c * self.g[0] + s * self.g[1], -s * self.g[0] + c * self.g[1], self.g[2]])
        md = self.md0 + self.md1 @ q
        jzz = self.jzz0 + self.jzz1 @ q
        crz = self.cr0 + self.cr1 @ q
        M = np.empty((n + 1, n + 1))
        M[0, 0] = jzz
        M[0, 1:] = crz
        M[1:, 0] = crz
        M[1:, 1:] = self.Me
        f = np.empty(n + 1)
        f[0] = md[0] * gb[1] - md[1] * gb[0] - thd * (self.grzz @ qd)
        f[1:] = (self.ct0 @ gb - thd * (qd @ self.gez) - (self.oe0 + self.oe1 @ q) * thd * thd
                 - self.Ke @ q - self.De @ qd - self.ksigma)
        return np.linalg.solve(M, f)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        n = self.nq
        return np.concatenate([y[n + 1:], self.accelerations(y)])


def load(model_path=MODEL):
    """``(model spec, PlanarPendulum)`` of the benchmark scene."""
    from flexsim.model.loader import load_model

    model = load_model(model_path)
    return model, PlanarPendulum.from_sid(model.bodies["rod"].sid, model.simulation.gravity)


def reference(ode: PlanarPendulum, model, rtol: float = 1e-12):
    """``(times, {signal: values}, cpu)`` of the hand-written ODE (DOP853) at the model's
    output times, starting from rest at theta = 0, q = 0."""
    from scipy.integrate import solve_ivp

    sim = model.simulation
    n = int(round(sim.t_end / sim.output_step))
    times = np.linspace(0.0, sim.t_end, n + 1)
    y0 = np.zeros(2 * ode.nq + 2)
    cpu0 = time.process_time()
    # atol: rtol x the size of each coordinate (1 rad, 10 rad/s; the rod's deflection 1e-6 m
    # and its rate omega_1 x that), so that no coordinate is held below its round-off
    n = ode.nq
    size = np.concatenate([[1.0], np.full(n, 1e-6), [10.0], np.full(n, 2e-3)])
    sol = solve_ivp(ode.rhs, (0.0, sim.t_end), y0, method="DOP853", rtol=rtol, atol=rtol * size,
                    t_eval=times, dense_output=False)
    cpu = time.process_time() - cpu0
    if sol.status != 0:
        raise RuntimeError(f"reference failed: {sol.message}")
    y = sol.y
    sig = {SIGNALS[0]: y[0], SIGNALS[1]: y[1 + ode.nq]}
    for k in range(ode.nq):
        sig[f"bodies.rod.q.{k + 1}"] = y[1 + k]
    return times, sig, cpu


def errors(times, sig, out) -> dict:
    """Per signal: max |flexsim - reference| over the samples / range of the reference."""
    res = {}
    for name in SIGNALS:
        ref = sig[name]
        y = np.interp(times, out.time, out.signals[name]) if out.ok else np.full_like(ref, np.nan)
        span = float(ref.max() - ref.min()) or 1.0
        err = float(np.max(np.abs(y - ref)) / span)
        res[name] = err if math.isfinite(err) else math.inf
    return res


def sweep(model, times, sig, methods=METHODS, tolerances=TOLERANCES, budget=300.0):
    """Rows ``(method, tolerance or None, status, cpu, steps, {signal: error})``; the
    tolerance None is the model file's own settings."""
    from flexsim.studies.runs import RunSettings, simulator_runner

    from flexsim.settings import DEFAULT_INTEGRATOR, DEFAULT_TOLERANCE

    rows = []
    out = simulator_runner(model, RunSettings(max_cpu_time=budget))
    rows.append((model.simulation.integrator + " (model file)", None, out.status, out.cpu_time,
                 int(out.stats.get("steps", 0) or 0), errors(times, sig, out)))
    # the defaults: the model file without its integrator and tolerance lines
    out = simulator_runner(model, RunSettings(integrator=DEFAULT_INTEGRATOR, tolerance=DEFAULT_TOLERANCE,
                                              max_cpu_time=budget))
    rows.append((f"{DEFAULT_INTEGRATOR} (defaults)", None, out.status, out.cpu_time,
                 int(out.stats.get("steps", 0) or 0), errors(times, sig, out)))
    for m in methods:
        for tol in tolerances:
            out = simulator_runner(model, RunSettings(integrator=m, tolerance=tol, max_cpu_time=budget))
            rows.append((m, tol, out.status, out.cpu_time, int(out.stats.get("steps", 0) or 0),
                         errors(times, sig, out)))
            print(f"{m:14s} {tol:7.0e} {out.status:6s} {out.cpu_time:7.2f} s  worst "
                  f"{max(rows[-1][5].values()):.2e}", flush=True)
    return rows


def slopes(rows, method) -> dict:
    """Least-squares slope of log10(error) against log10(tolerance) per signal, over the
    resolved points (error above 1e-11: the reference's own error is ~1e-12)."""
    out = {}
    pts = [r for r in rows if r[0] == method and r[1] is not None and r[2] == "ok"]
    for name in SIGNALS:
        xy = [(math.log10(r[1]), math.log10(r[5][name])) for r in pts if 1e-11 < r[5][name] < math.inf]
        if len(xy) >= 3:
            x, y = np.array(xy).T
            out[name] = float(np.polyfit(x, y, 1)[0])
    return out


def write(rows, ref_cpu, dop_rows, out_dir: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    from flexsim.studies.output import machine_info

    machine = machine_info()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=True)
    groups = (("mechanism", SIGNALS[:2]), ("elastic", SIGNALS[2:]))
    for ax, (title, names) in zip(axes, groups):
        for m in dict.fromkeys(r[0] for r in rows if r[1] is not None):
            pts = [r for r in rows if r[0] == m and r[1] is not None and r[2] == "ok"]
            if not pts:
                continue
            ax.loglog([r[1] for r in pts], [max(max(r[5][n] for n in names), 1e-16) for r in pts],
                      "o-", label=m)
        ax.axhline(1e-7, color="grey", ls="--", lw=0.8, label="1e-7 of the range")
        ax.set_xlabel("tolerance (rtol) [-]")
        ax.set_title(f"{title} signals: {', '.join(n.split('.', 1)[1] for n in names)}", fontsize=9)
        ax.invert_xaxis()
        ax.grid(True, which="both", lw=0.3)
    axes[0].set_ylabel("max error / signal range [-]")
    axes[1].legend(fontsize=8)
    fig.suptitle("Small-deflection pendulum against the hand-written DOP853 reference", fontsize=10)
    fig.tight_layout()
    png = fig_dir / "convergence-pendulum.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)

    lines = ["| method | tolerance | status | CPU [s] | steps | " + " | ".join(f"`{n}`" for n in SIGNALS) + " |",
             "|---|---|---|---|---|" + "---|" * len(SIGNALS)]
    for m, tol, st, cpu, steps, errs in rows:
        tcell = f"{tol:.0e}" if tol is not None else ("default" if m.endswith("(defaults)") else "model")
        lines.append(f"| {m} | {tcell} | {st} | {cpu:.2f} | {steps} | "
                     + " | ".join(f"{errs[n]:.1e}" for n in SIGNALS) + " |")
    slope_lines = ["| method | " + " | ".join(f"`{n}`" for n in SIGNALS) + " |",
                   "|---|" + "---|" * len(SIGNALS)]
    for m in dict.fromkeys(r[0] for r in rows if r[1] is not None):
        sl = slopes(rows, m)
        slope_lines.append(f"| {m} | " + " | ".join(f"{sl[n]:.2f}" if n in sl else "-" for n in SIGNALS) + " |")
    dop = ["| DOP853 rtol | CPU [s] | worst error |", "|---|---|---|"]
    dop += [f"| {r:.0e} | {c:.2f} | {e:.1e} |" for r, c, e in dop_rows]
    text = TEMPLATE.format(machine=machine, ref_cpu=ref_cpu, table="\n".join(lines),
                           slopes="\n".join(slope_lines), dop="\n".join(dop))
    md = out_dir / "convergence.md"
    tmp = md.with_suffix(".md.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(md)
    print(f"wrote {md} and {png}")


TEMPLATE = """# Convergence of the integrators (issue 15)

Generated by `python benchmarks/convergence.py` (machine: {machine}).

## The benchmark

`benchmarks/convergence/pendulum.toml`: a 0.3 m steel bar (30 x 10 mm, bending in the swing
plane, 1 % modal damping, its first bending mode at 279 Hz) released from the horizontal as
a pendulum, 0.5 s (a swing to the other side). The bending coordinate (tip deflection) stays
below 7e-7 m: weighted like the positions (atol = tolerance in metres, before issue 15) it
would be uncontrolled at any practical tolerance.

Reference: the same equations written by hand in minimal coordinates `(theta, q)`
(`benchmarks/convergence.py`, `PlanarPendulum`: the planar restriction of the body
equations of `docs/theory-simulator.md` section 2 with the rod's SID terms), integrated with
scipy's DOP853 at rtol 1e-12 ({ref_cpu:.1f} CPU-s). flexsim integrates absolute body
coordinates with a revolute-joint constraint, so only the SID data are shared.
`tests/flexsim/solvers/test_convergence_benchmark.py` compares the two right-hand sides at
random states (agreement to 1e-9 relative) and checks the model file's settings.

Error of a signal: max over the 2 ms samples of |flexsim - reference| / range of the
reference signal. The first row uses the model file's settings as they are (`radau-index1`,
tolerance 1e-6); the second the defaults, i.e. the model file without its `integrator` and
`tolerance` lines: `auto` (which runs `radau-index1` on a model with flexible bodies,
`flexsim/solvers/auto.py`) at tolerance 1e-6.

## Errors

{table}

Observed order (slope of log error against log tolerance over the resolved points):

{slopes}

![convergence](figures/convergence-pendulum.png)

The same ODE with DOP853 at looser tolerances (CPU time of the hand-written model, for
scale):

{dop}

## Reading it

* The bar of issue 15, "with the model file's settings and no tolerance given, every signal
  within 1e-4 of its range", holds for the model file's settings (first row) and for the
  defaults (second row: no integrator and no tolerance given); both are tested in
  `tests/flexsim/solvers/test_convergence_benchmark.py`.
* Why the default is not plain `gen-alpha` (measured, tested there; `docs/theory-simulator.md`
  section 5): the rod, released undeformed, rings at ~1.5 kHz (its pinned frequency) with a
  third of its coordinate's range, decaying within ~10 ms. gen-alpha's elastic error at
  tolerance 1e-6 (2.0e-3) is made there (1.8e-5 after 0.1 s). It is the method's
  second-order truncation error of that resolved oscillation: fixed steps of 16, 8 and 4 us
  over the first 10 ms give 5.3e-3, 1.35e-3 and 3.4e-4 (order 2.0; the adaptive run's steps
  there are ~8 us); `rho_inf` = 1 (no numerical damping) changes it by 6 %; the local
  estimate is 1.6 x the phase error of a step (amplification matrix), so it does not
  underestimate, but the phase errors of the ~500 steps of the ringing add up coherently.
  Meeting 1e-4 with gen-alpha takes ~2 us steps there: tolerance 1e-9 (1.05e-4 at 1e-8),
  or its option `run_error` at 1e-6 (3.8e-5, 6 x the steps; tested). `radau-index1` (order 5) meets 2.5e-6 in 418 steps.
  The mechanism signals are within 1e-4 with gen-alpha at any tolerance of the table.
* Error weights per coordinate (`flexsim/solvers/weights.py`, `docs/theory-simulator.md`
  section 5.4) are what lets the elastic coordinate converge with the mechanism: its
  absolute tolerance is rtol times the mode's static response to the body's weight
  (5.0e-6 m here), floored at round-off (3e-16 here, below rtol x 5.0e-6 down to 1e-10).
* `radau-index1` and `rk45-index1` have tolerance proportionality: slope ~1 in every signal,
  the elastic coordinate included, below 1e-7 of its range from tolerance 1e-8
  (`radau-index1`) or 1e-9 (`rk45-index1`) on. `rk45-index1` is held by the stability limit
  of the stiff mode (about 2200 steps at any tolerance); `bdf-index1` (scipy's, orders 1-5)
  converges more slowly in the elastic coordinate and at the highest cost.
* `ida` (SUNDIALS, variable-order BDF on the GGL form) costs about what `radau-index1` costs
  at equal error (e.g. 2.7e-6 at 1e-8 against radau's 2.5e-6 at 1e-6, ~1 CPU-s each); in
  the mechanism it converges at slope ~1 between 1e-6 and 1e-8 (0.9 over the table), its
  elastic coordinate at 0.85 (tested), below 1e-7 of its range at 1e-10. The error is BDF's own in the start-up ringing (scipy's BDF
  leaves the same at 1e-6), not the GGL form, the Jacobian, the multipliers' weights or the
  interpolated samples (each examined, `docs/theory-simulator.md` section 5.5). At the
  default tolerance it misses the bar in the elastic coordinate, so `auto` does not choose it.
* `gen-alpha` is second order in the step and its estimate is a local error per step, so the
  step falls as tol^(1/3) and the global error as tol^(2/3) at best; at loose tolerances the
  step bound `h_max` = output step holds the mechanism signals at their 2 ms error
  (250 steps of 0.1 x the tolerance each). Use it for speed at moderate accuracy (the
  shipped scenes name it: there it is 2.5-4.5 x faster than `radau-index1`).
* The hand-written 4-state ODE with DOP853 is cheaper than flexsim at equal error: flexsim
  assembles a general 12-coordinate constrained system. CPU times: a shared 2-core machine
  under heavy load (several runs at once), so compare them within this table only.
"""


def main(argv=None) -> None:
    import json

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="three tolerances, two methods")
    ap.add_argument("--out", default=str(HERE.parent / "docs"), help="docs directory")
    ap.add_argument("--methods", nargs="+", default=list(METHODS), help="integrators swept")
    ap.add_argument("--rows-out", help="write the sweep's rows to this JSON file instead of the docs")
    ap.add_argument("--from-rows", nargs="+", help="write the docs from these JSON files (no runs)")
    ap.add_argument("--budget", type=float, default=300.0, help="CPU budget [s] per run")
    ap.add_argument("--tolerances", nargs="+", type=float, default=list(TOLERANCES), help="tolerances swept")
    args = ap.parse_args(argv)
    model, ode = load()
    times, sig, ref_cpu = reference(ode, model)
    if args.from_rows:
        rows, seen = [], set()
        for f in args.from_rows:
            for r in json.loads(Path(f).read_text()):
                key = (r[0], r[1])
                if key not in seen:
                    seen.add(key)
                    rows.append((r[0], r[1], r[2], r[3], r[4], {k: float(v) for k, v in r[5].items()}))
        order = {m: i for i, m in enumerate(METHODS)}
        rows.sort(key=lambda r: (-1, 0.0) if r[1] is None else (order.get(r[0], len(order)), -r[1]))
    elif args.quick:
        rows = sweep(model, times, sig, methods=("radau-index1", "gen-alpha"), tolerances=(1e-4, 1e-6, 1e-8))
    else:
        rows = sweep(model, times, sig, methods=args.methods, tolerances=args.tolerances, budget=args.budget)
    if args.rows_out:
        Path(args.rows_out).write_text(json.dumps(rows))
        return
    dop_rows = []
    for r in (1e-4, 1e-6, 1e-8, 1e-10):
        t2, s2, c2 = reference(ode, model, rtol=r)
        dop_rows.append((r, c2, max(float(np.max(np.abs(s2[n] - sig[n])) / (np.ptp(sig[n]) or 1.0))
                                    for n in SIGNALS)))
    write(rows, ref_cpu, dop_rows, Path(args.out))


if __name__ == "__main__":
    main()
