"""Benchmark of ``fembs reduce``: wall time and peak memory per stage against model size.

Builds steel bars (1 m x 50 mm x 50 mm, tet10, interfaces root and tip) of growing
size, runs the whole reduction (10 modes, free frame, validation on; FRMs at the tip
and the geometric-stiffness load cases as separate stages) in a fresh subprocess per
size, and writes a Markdown table, a CSV and a PNG chart:

    .venv/bin/python benchmarks/reduce.py --dofs 10e3 30e3 67e3 150e3 [--out docs] [--solver superlu]

``--solvers 10e3 67e3`` instead times the sparse direct backends on each bar's K_ii
(factorization and block solves, best of 3) and prints a Markdown table.

``--vs-ccx`` runs issue 16's row instead: ``fembs reduce`` of the 67k-DOF bar (12 modes,
``--frame root``, ``--format sid_fem``, validation on) and CalculiX's 12-mode frequency
analysis (``*FREQUENCY``, the root face clamped, mode shapes written) of the same mesh, each
as its own process, back to back ``--repeat`` times (alternating which goes first), and
prints the median ratios fembs / CalculiX of wall time and of CPU time with the machine:

    .venv/bin/python benchmarks/reduce.py --vs-ccx [--dofs 67e3] [--repeat 5] [--ccx-threads 2]

CalculiX (``ccx``, e.g. Debian's ``calculix-ccx``) runs with ``OMP_NUM_THREADS`` =
``--ccx-threads``; fembs with its defaults. Both models are the same: the gmsh tet10 mesh,
steel, and the root face held (fembs: the rbe2 master of ``root`` clamped, which holds
every node of the face; CalculiX: ``*BOUNDARY`` on those nodes), so the two frequency lists
must agree, and the difference is printed.

Each stage's peak resident memory is sampled every 10 ms by a thread reading
/proc/self/status (Linux).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

STAGES = ("mesh", "read mesh", "assemble", "coupling", "craig-bampton", "modal analysis",
          "frequency response modes", "validate", "SID terms", "geometric stiffness", "write")
#: Stages beyond the plain reduction of the issue's 5 s target (issue 4's additions).
EXTRA = ("mesh", "frequency response modes", "geometric stiffness")
#: Measured: the default bar has 56,886 DOFs at element size 0.01101 m; with only a few
#: elements across the 50 mm section the count grows like size^-2.45 in this range.
DOF_REF, SIZE_REF, SIZE_EXPONENT = 56886, 0.01101, 2.45


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return 0.0


class _Sampler:
    def __init__(self):
        self.peak = 0.0
        self._stop = False
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        while not self._stop:
            self.peak = max(self.peak, _rss_mb())
            time.sleep(0.01)

    def reset(self) -> float:
        p = max(self.peak, _rss_mb())
        self.peak = _rss_mb()
        return p

    def stop(self):
        self._stop = True


def _warm_up() -> None:
    """Load the compiled assembly kernel (numba's on-disk cache, ~0.3 s) and the heavy
    imports before timing, so that 'assemble' measures assembly, not start-up."""
    import numpy as np

    from fembs_py.fe.assembly import assemble
    from fembs_py.mesh.examples import bar  # noqa: F401  (gmsh import)
    from fembs_py.sid import io  # noqa: F401

    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    assemble(pts, np.arange(4)[None], np.ones(1), np.ones(1), np.ones(1))  # one tet4


def run_one(dofs: float, workdir: Path, frm: bool = True) -> dict:
    """One size, in this process (called in a subprocess by ``main``)."""
    from fembs_py.mesh.examples import bar
    from fembs_py.reduction.pipeline import run_reduce
    from fembs_py.reduction.solver import choose_backend

    size = SIZE_REF * (DOF_REF / dofs) ** (1 / SIZE_EXPONENT)
    _warm_up()
    sampler = _Sampler()
    times, peaks, cpu = {}, {}, {}
    t = time.perf_counter()
    path = bar(workdir / "bar.msh", size=size)
    times["mesh"] = time.perf_counter() - t
    peaks["mesh"] = sampler.reset()
    # stage boundaries are reported by the pipeline's progress callback
    current = ["read mesh", time.process_time()]

    def progress(stage: str) -> None:
        peaks[current[0]] = max(peaks.get(current[0], 0.0), sampler.reset())
        cpu[current[0]] = cpu.get(current[0], 0.0) + time.process_time() - current[1]
        current[:] = [stage, time.process_time()]

    res = run_reduce(path, output=workdir / "bar.sid.h5", progress=progress, surface=True,
                     frm=["tip"] if frm else (), geometric_stiffness=frm)
    progress("")
    sampler.stop()
    times.update(res.timings)
    red = res.reduction
    rep = res.validation
    return {
        "dofs": red.fe.n_dofs, "elements": red.fe.mesh.n_elements, "size": size,
        "backend": choose_backend(red.cb.V.shape[0] - red.cb.nb), "n_frm": res.frm.n_frm if res.frm else 0,
        "load_cases": len(res.sid.load_cases),
        "times": times, "peaks": peaks, "cpu": sum(cpu.values()),
        "assembly_dof_per_s": red.fe.n_dofs / times["assemble"],
        "max_freq_error": float(abs(rep.frequency_error).max()),
        "interior_vectors": len(red.cb.fixed_frequencies),
        "f1": float(red.frequencies[0]),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--dofs", type=float, nargs="+", help="sizes (default 10e3 30e3 67e3 150e3; --vs-ccx: 67e3)")
    p.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs"))
    p.add_argument("--repeat", type=int,
                   help="runs per size up to 100k DOFs; the fastest is kept (the machine may be shared); "
                        "default 2 (--vs-ccx: 3 pairs, the median is printed)")
    p.add_argument("--solver", choices=["auto", "pardiso", "superlu", "superlu-colamd"], default="auto",
                   help="sparse direct backend (sets FEMBS_SOLVER for the runs)")
    p.add_argument("--no-frm", action="store_true", help="skip the FRM and geometric-stiffness stages")
    p.add_argument("--solvers", type=float, nargs="+", metavar="DOFS",
                   help="time the solver backends on these bars' K_ii instead")
    p.add_argument("--name", default="fembs-reduce-benchmark", help="stem of the .md/.csv/.png files")
    p.add_argument("--vs-ccx", action="store_true",
                   help="issue 16's row: fembs reduce against CalculiX's frequency analysis of the same mesh")
    p.add_argument("--ccx", default="ccx", help="CalculiX executable (with --vs-ccx)")
    p.add_argument("--ccx-threads", type=int, default=os.cpu_count() or 1,
                   help="OMP_NUM_THREADS for CalculiX (default: the machine's cores)")
    p.add_argument("--modes", type=int, default=12, help="modes of both runs (with --vs-ccx)")
    p.add_argument("--one", type=float, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.vs_ccx:
        return vs_ccx((args.dofs or [67e3])[0], args.repeat or 3, args.ccx, args.ccx_threads, args.modes)
    args.dofs, args.repeat = args.dofs or [10e3, 30e3, 67e3, 150e3], args.repeat or 2
    if args.one:
        with tempfile.TemporaryDirectory() as d:
            print(json.dumps(run_one(args.one, Path(d), frm=not args.no_frm)))
        return 0
    if args.solvers:
        print(solver_table(args.solvers))
        return 0
    env = dict(os.environ, FEMBS_SOLVER=args.solver)
    rows = []
    for n in args.dofs:
        best = None
        for _ in range(args.repeat if n <= 100e3 else 1):
            cmd = [sys.executable, __file__, "--one", str(n)] + (["--no-frm"] if args.no_frm else [])
            out = subprocess.run(cmd, capture_output=True, text=True, env=env)
            if out.returncode != 0:
                print(out.stderr, file=sys.stderr)
                return 1
            row = json.loads(out.stdout.strip().splitlines()[-1])
            wall = sum(v for k, v in row["times"].items() if k not in EXTRA)
            if best is None or wall < best[0]:
                best = (wall, row)
        row = best[1]
        rows.append(row)
        total = sum(v for k, v in row["times"].items() if k not in EXTRA)
        extra = {k: row["times"].get(k, 0.0) for k in EXTRA[1:]}
        print(f"{row['dofs']:>8} DOFs [{row['backend']}]: reduce {total:7.2f} s (mesh {row['times']['mesh']:.2f} s, "
              f"FRM {extra['frequency response modes']:.2f} s, geometric {extra['geometric stiffness']:.2f} s), "
              f"assembly {row['assembly_dof_per_s'] / 1e3:.0f}k DOF/s, peak {max(row['peaks'].values()):.0f} MB, "
              f"cpu {row['cpu']:.2f} s, max freq err {row['max_freq_error']:.1e}, load {os.getloadavg()[0]:.1f}",
              flush=True)
    outdir = Path(args.out)
    outdir.mkdir(parents=True, exist_ok=True)
    machine = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
               f"{os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2**30:.0f} GB, "
               f"Python {platform.python_version()}, load average at start {os.getloadavg()[0]:.1f}")
    _write(rows, outdir, machine + f", solver {args.solver}", args.name)
    return 0


def machine_line() -> str:
    """CPU model, cores, OS, Python (``flexsim.machine``), memory and the current load average."""
    from flexsim.machine import machine_info

    return (f"{machine_info()}, {os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2**30:.0f} GB, "
            f"load average {os.getloadavg()[0]:.2f}")


def write_ccx_deck(mesh, path: Path, held: str, modes: int, E: float = 210e9, nu: float = 0.3,
                   rho: float = 7850.0) -> Path:
    """CalculiX deck of a tet10 ``SolidMesh``: C3D10, one material, ``held``'s nodes fixed,
    a ``modes``-mode ``*FREQUENCY`` step writing the mode shapes (``*NODE FILE U``).

    meshio/VTK's tet10 node order is Abaqus' C3D10 order (mid-edge nodes 12 23 31 14 24 34).
    Coordinates with 13 significant digits: CalculiX reads at most 20 characters a field.
    """
    import numpy as np

    if mesh.order != 2:
        raise ValueError(f"{mesh.source}: the comparison needs a tet10 mesh")
    with open(path, "w") as f:
        f.write("*NODE, NSET=NALL\n")
        np.savetxt(f, np.column_stack([np.arange(1, mesh.n_nodes + 1), mesh.points]), fmt="%d,%.12e,%.12e,%.12e")
        f.write("*ELEMENT, TYPE=C3D10, ELSET=EALL\n")
        np.savetxt(f, np.column_stack([np.arange(1, len(mesh.tets) + 1), mesh.tets + 1]), fmt="%d", delimiter=",")
        f.write("*NSET, NSET=HELD\n")
        ids = mesh.interfaces[held] + 1
        f.writelines(",".join(map(str, ids[i:i + 16])) + "\n" for i in range(0, len(ids), 16))
        f.write(f"*BOUNDARY\nHELD,1,3\n*MATERIAL, NAME=STEEL\n*ELASTIC\n{E:.6e},{nu}\n*DENSITY\n{rho}\n"
                f"*SOLID SECTION, ELSET=EALL, MATERIAL=STEEL\n*STEP\n*FREQUENCY\n{modes}\n*NODE FILE\nU\n"
                "*END STEP\n")
    return path


def ccx_frequencies(dat: Path) -> list[float]:
    """Eigenfrequencies [Hz] from a CalculiX ``.dat`` (the EIGENVALUE OUTPUT table)."""
    out, inside = [], False
    for line in dat.read_text().splitlines():
        if "E I G E N V A L U E   O U T P U T" in line:
            inside = True
            continue
        parts = line.split()
        if inside and len(parts) == 5 and parts[0].isdigit():
            out.append(float(parts[3]))
        elif inside and out and not parts:
            break
    return out


def _timed(cmd, cwd: Path, env: dict) -> tuple[float, float]:
    """Wall and CPU seconds (user + system, the child and its threads) of one process."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed ({out.returncode}):\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def vs_ccx(dofs: float, repeat: int, ccx: str, threads: int, modes: int) -> int:
    """Issue 16's row: ``fembs reduce`` against CalculiX's frequency analysis, same mesh."""
    import shutil
    import statistics

    import numpy as np

    from fembs_py.mesh.examples import bar
    from fembs_py.mesh.read import read_mesh
    from fembs_py.sid.io import read_sid

    exe = shutil.which(ccx)
    if exe is None:
        print(f"CalculiX {ccx!r} not found (Debian: apt-get install calculix-ccx; or --ccx PATH)", file=sys.stderr)
        return 2
    fembs = [sys.executable, "-c", "import sys; from cli.fembs import console_main; sys.exit(console_main())"]
    size = SIZE_REF * (DOF_REF / dofs) ** (1 / SIZE_EXPONENT)
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        msh = bar(work / "bar.msh", size=size)
        mesh = read_mesh(msh)
        write_ccx_deck(mesh, work / "bar_ccx.inp", "root", modes)
        reduce_cmd = fembs + ["reduce", str(msh), "--modes", str(modes), "--frame", "root",
                              "--format", "sid_fem", "-o", str(work / "bar.SID_FEM")]
        env_f = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
        env_f.pop("PYTHONDONTWRITEBYTECODE", None)  # a user's install has its bytecode
        env_c = dict(os.environ, OMP_NUM_THREADS=str(threads))
        ccx_cmd = [exe, "-i", "bar_ccx"]
        _timed(reduce_cmd, work, env_f)  # warm-up: numba's cache, the page cache (not timed)
        print(f"machine: {machine_line()}", flush=True)
        print(f"mesh: {mesh.n_nodes * 3} DOFs, {len(mesh.tets)} tet10; {modes} modes, root held; "
              f"CalculiX {exe} with OMP_NUM_THREADS={threads}; fembs: {' '.join(reduce_cmd[3:])}", flush=True)
        rows = []
        for k in range(repeat):
            order = [("fembs", reduce_cmd, env_f), ("ccx", ccx_cmd, env_c)]
            res = {name: _timed(cmd, work, env) for name, cmd, env in (order if k % 2 == 0 else order[::-1])}
            rows.append(res)
            print(f"run {k + 1}: fembs {res['fembs'][0]:6.2f} s wall {res['fembs'][1]:6.2f} CPU-s | ccx "
                  f"{res['ccx'][0]:6.2f} s wall {res['ccx'][1]:6.2f} CPU-s | ratio wall "
                  f"{res['fembs'][0] / res['ccx'][0]:.3f} CPU {res['fembs'][1] / res['ccx'][1]:.3f} | "
                  f"load {os.getloadavg()[0]:.1f}", flush=True)
        f_ccx = np.array(ccx_frequencies(work / "bar_ccx.dat"))
        f_fembs = read_sid(work / "bar.SID_FEM").eigenfrequencies()[:len(f_ccx)]
    med = {key: {n: statistics.median(r[n][i] for r in rows) for n in ("fembs", "ccx")}
           for i, key in enumerate(("wall", "cpu"))}
    ratio_wall = statistics.median(r["fembs"][0] / r["ccx"][0] for r in rows)
    ratio_cpu = statistics.median(r["fembs"][1] / r["ccx"][1] for r in rows)
    print(f"median of {repeat}: fembs {med['wall']['fembs']:.2f} s wall / {med['cpu']['fembs']:.2f} CPU-s, "
          f"CalculiX {med['wall']['ccx']:.2f} s wall / {med['cpu']['ccx']:.2f} CPU-s")
    print(f"ratio fembs / CalculiX (median of the per-run ratios): wall {ratio_wall:.3f}, CPU {ratio_cpu:.3f}")
    if len(f_ccx) == len(f_fembs) and len(f_ccx):
        print(f"frequencies: max |f_fembs / f_ccx - 1| = {np.max(np.abs(f_fembs / f_ccx - 1)):.1e} over "
              f"{len(f_ccx)} modes ({f_ccx[0]:.4f} .. {f_ccx[-1]:.2f} Hz)")
    print(f"machine at the end: {machine_line()}")
    return 0


def _bar_kii(dofs: float, workdir: Path):
    """K_ii (all masters clamped) of the benchmark bar with about ``dofs`` DOFs."""
    from fembs_py.fe.model import build_fe_model
    from fembs_py.mesh.examples import bar
    from fembs_py.mesh.read import read_mesh
    from fembs_py.reduction.coupling import build_coupling

    size = SIZE_REF * (DOF_REF / dofs) ** (1 / SIZE_EXPONENT)
    fe = build_fe_model(read_mesh(bar(workdir / "bar.msh", size=size)))
    cpl = build_coupling(fe.mesh, "rbe2")
    K = cpl.project(fe.K)
    ni = K.shape[0] - cpl.n_boundary
    return K[:ni, :ni].tocsc()


def solver_table(sizes, repeat: int = 3, natural_max: int = 15_000) -> str:
    """Factorization and solve times of every backend on the bars' K_ii (best of ``repeat``)."""
    import numpy as np
    from scipy.sparse.linalg import splu

    from fembs_py.reduction.solver import factorize, pardiso_available

    def superlu(spec):
        return lambda A: splu(A, permc_spec=spec, diag_pivot_thresh=0.0, options=dict(SymmetricMode=True)).solve

    cases = {"SuperLU NATURAL": superlu("NATURAL"), "SuperLU MMD(A^T+A)": superlu("MMD_AT_PLUS_A"),
             "SuperLU COLAMD": lambda A: splu(A).solve}
    if pardiso_available():
        cases["PARDISO (MKL)"] = lambda A: factorize(A, backend="pardiso").solve
    lines = ["| K_ii rows | backend | factorization [s] | 1 RHS [s] | 60 RHS block [s] | factorization speed vs SuperLU MMD |",
             "|---|---|---|---|---|---|"]
    for dofs in sizes:
        with tempfile.TemporaryDirectory() as d:
            A = _bar_kii(dofs, Path(d))
        n = A.shape[0]
        rng = np.random.default_rng(0)
        b1, b60 = rng.standard_normal(n), rng.standard_normal((n, 60))
        ref = None
        for name, fac in cases.items():
            if name.endswith("NATURAL") and n > natural_max:
                lines.append(f"| {n} | {name} | not run (60 M factor entries, 29 s already at 10k rows) | | | |")
                continue
            tf, t1, t60 = [], [], []
            for _ in range(1 if name.endswith("NATURAL") else repeat):  # ~100x slower: once is enough
                t = time.perf_counter()
                solve = fac(A)
                tf.append(time.perf_counter() - t)
                t = time.perf_counter()
                solve(b1)
                t1.append(time.perf_counter() - t)
                t = time.perf_counter()
                x = solve(b60)
                t60.append(time.perf_counter() - t)
                del solve
            res = np.linalg.norm(A @ x - b60) / np.linalg.norm(b60)
            ref = min(tf) if name.startswith("SuperLU MMD") else ref
            ratio = f"{ref / min(tf):.2f}" if ref else "-"
            lines.append(f"| {n} | {name} | {min(tf):.3f} | {min(t1):.3f} | {min(t60):.3f} | {ratio} |")
            print(lines[-1], f"residual {res:.0e}", file=sys.stderr, flush=True)
    return "\n".join(lines)


def _write(rows, outdir: Path, machine: str, name: str = "fembs-reduce-benchmark") -> None:
    stages = [s for s in STAGES if any(s in r["times"] for r in rows)]
    core = [s for s in stages if s not in EXTRA]
    with open(outdir / f"{name}.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["dofs", "elements"] + [f"t_{s} [s]" for s in stages] + [f"mem_{s} [MB]" for s in stages])
        for r in rows:
            w.writerow([r["dofs"], r["elements"]] + [f"{r['times'].get(s, 0):.3f}" for s in stages]
                       + [f"{r['peaks'].get(s, 0):.0f}" for s in stages])
    lines = [f"Machine: {machine}.", "",
             "Wall time per stage [s]. 'reduction' is the issue's end-to-end target: every stage but the "
             "meshing and issue 4's FRM and geometric-stiffness stages; 'all' includes those two "
             "(FRMs at the tip, 21 unit load cases). CPU time is the whole run's.", "",
             "| DOFs | elements | solver | " + " | ".join(stages) + " | reduction [s] | all [s] | CPU [s] | "
             "peak RSS [MB] | assembly [DOF/s] | max freq. error |",
             "|" + "---|" * (len(stages) + 9)]
    for r in rows:
        total = sum(r["times"].get(k, 0.0) for k in core)
        every = sum(v for k, v in r["times"].items() if k != "mesh")
        lines.append(f"| {r['dofs']} | {r['elements']} | {r.get('backend', '-')} | "
                     + " | ".join(f"{r['times'].get(s, 0):.2f}" for s in stages)
                     + f" | {total:.2f} | {every:.2f} | {r['cpu']:.2f} | {max(r['peaks'].values()):.0f} | "
                     f"{r['assembly_dof_per_s']:.3g} | "
                     f"{r['max_freq_error']:.1e} |")
    (outdir / f"{name}.md").write_text("\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    x = [r["dofs"] for r in rows]
    for s in stages:
        a1.loglog(x, [max(r["times"].get(s, 0), 1e-3) for r in rows], "o-", label=s)
        a2.semilogx(x, [r["peaks"].get(s, 0) for r in rows], "o-", label=s)
    a1.set_xlabel("DOFs")
    a1.set_ylabel("wall time per stage [s]")
    a1.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=7)
    ram = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    a2.axhline(ram, color="k", ls="--", lw=1)
    a2.text(x[0], ram * 0.97, "this machine's memory", va="top", fontsize=7)
    a2.set_xlabel("DOFs")
    a2.set_ylabel("peak resident memory during stage [MB]")
    a2.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"fembs reduce, tet10 bar, 10 modes ({machine})", fontsize=8)
    fig.tight_layout()
    fig.savefig(outdir / f"{name}.png", dpi=110)


if __name__ == "__main__":
    sys.exit(main())
