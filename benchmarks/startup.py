"""Speed as the user feels it (issue 16): the first run after an install, a warm run by stage,
the slider crank's integration and ``flexsim --help``, for this checkout and, with ``--before REV``, for an
earlier commit of the same repository run side by side.

Usage::

    python benchmarks/startup.py                 # this checkout only
    python benchmarks/startup.py --before df22dec --repeats 3 --colds 3
    python benchmarks/startup.py --kernels       # compile time per kernel, empty cache

Every measurement is a separate ``python -m cli.flexsim run examples/slider_crank/model.toml``
process (``PYTHONPATH`` set to the source tree measured). "Cold" gives it a new, empty
``NUMBA_CACHE_DIR`` (and ``FLEXSIM_CACHE_DIR``, the beam's bending forms), so numba compiles
every kernel; "warm" reuses the caches the last cold run filled (``--colds N``: N cold runs
per tree, median and each one printed). CPU time is the child's user + system time (``os.wait4``): the machine may be shared,
and CPU time is what other jobs disturb least; wall time is printed beside it. The compile
cost is cold CPU minus the median warm CPU. The stage split of a warm run comes from a child
that does the CLI's work step by step (``--stages``, used internally). Prints Markdown rows.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = "examples/slider_crank/model.toml"


def machine() -> str:
    """One line: the machine (``flexsim.studies.output.machine_info``), numba, load, date."""
    from flexsim.studies.output import machine_info

    try:
        import numba

        nb = numba.__version__
    except ImportError:  # pragma: no cover - numba is a dependency
        nb = "?"
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    return (f"{machine_info()}, numba {nb}, load average {load}, "
            f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")


def _child(args: list[str], src: Path, cache: Path,
           extra: dict | None = None) -> tuple[float, float, str]:
    """Run ``python ARGS`` with PYTHONPATH=src, NUMBA_CACHE_DIR=cache, FLEXSIM_CACHE_DIR beside
    it (and the environment ``extra``): (wall s, CPU s, stdout)."""
    # the beam's bending-form cache beside the numba cache: empty on a cold run as well
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache), MPLBACKEND="Agg",
               FLEXSIM_CACHE_DIR=f"{cache}-forms", **(extra or {}))
    # a user's install has its bytecode (pip compiles it, an editable install writes it at
    # the first import): with PYTHONDONTWRITEBYTECODE set, as on some CI hosts, every run
    # compiled the product's ~80 modules again (0.15 s of a warm run measured)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    t0 = time.perf_counter()
    p = subprocess.Popen([sys.executable, *args], cwd=src, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    out = p.stdout.read()
    err = p.stderr.read()
    p.stdout.close()
    p.stderr.close()
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} in {src} failed ({p.returncode}):\n{err[-2000:]}")
    return wall, ru.ru_utime + ru.ru_stime, out


def _stats_cpu(results: Path) -> tuple[float, int]:
    """(cpu_time, steps) of a results file's /stats, read with h5py directly."""
    import h5py

    with h5py.File(results, "r") as f:
        st = f["stats"].attrs
        return float(st["cpu_time"]), int(st["steps"])


def stages(model: str, out: str) -> dict:
    """The CLI's work step by step in this process: CPU seconds per stage (JSON to stdout)."""
    t = time.process_time
    marks = {"start": t()}
    import flexsim
    import cli.flexsim_run  # noqa: F401  (what `flexsim run` imports)

    marks["cli imports"] = t()  # light: numpy, h5py, scipy come with flexsim.load
    m = flexsim.load(model)
    marks["flexsim.load (with its imports)"] = t()
    from flexsim.build import build_system

    system = build_system(m.spec)
    marks["build_system"] = t()
    system.warm_up()
    marks["numba cache load"] = t()
    res = m.run(out, plot=False)
    marks["run (build, integrate, write)"] = t()
    if m.spec.outputs.plot and m.spec.outputs.signals:
        from flexsim.plot import plot_signals

        plot_signals(res.results_path)
    marks["plot"] = t()
    keys = list(marks)
    d = {k: marks[k] - marks[p] for p, k in zip(keys, keys[1:])}
    d["/stats cpu_time"] = float(res.stats.cpu_time)
    d["steps"] = int(res.stats.steps)
    return d


def kernel_profile(model: str) -> dict:
    """Compile time per kernel of ``System.warm_up`` in this process (run it on an empty
    ``NUMBA_CACHE_DIR``): CPU seconds per compiled function, exclusive of the functions it
    compiles while typing its calls, counted around ``Dispatcher.compile`` (so that the cache
    write is included); the signatures each function was compiled for (numba's
    ``numba:compile`` event); the time per compiler pass (``numba:run_pass``)."""
    from collections import defaultdict

    from numba.core import dispatcher, event

    clock = time.process_time
    stack: list[list] = []  # [name, start, time of nested compiles]
    own: dict = defaultdict(float)
    sigs: dict = defaultdict(list)
    passes: dict = defaultdict(float)
    pstack: list[list] = []
    orig = dispatcher.Dispatcher.compile

    def compile_(self, sig):
        stack.append([self.py_func.__name__, clock(), 0.0])
        try:
            return orig(self, sig)
        finally:
            name, t0, nested = stack.pop()
            d = clock() - t0
            own[name] += d - nested
            if stack:
                stack[-1][2] += d

    class Compiles(event.Listener):
        def on_start(self, ev):
            sigs[ev.data["dispatcher"].py_func.__name__].append(str(ev.data["args"]))

        def on_end(self, ev):
            pass

    class Passes(event.Listener):
        def on_start(self, ev):
            pstack.append([ev.data["name"].split(" [")[0], clock(), 0.0])

        def on_end(self, ev):
            name, t0, nested = pstack.pop()
            d = clock() - t0
            passes[name] += d - nested
            if pstack:
                pstack[-1][2] += d

    dispatcher.Dispatcher.compile = compile_
    event.register("numba:compile", Compiles())
    event.register("numba:run_pass", Passes())
    import flexsim
    from flexsim.build import build_system

    system = build_system(flexsim.load(model).spec)
    t0 = clock()
    system.warm_up()
    total = clock() - t0
    dispatcher.Dispatcher.compile = orig
    return dict(total=total, compiled={k: dict(cpu=own[k], signatures=sigs[k]) for k in sigs},
                passes=dict(passes))


def kernel_table(prof: dict) -> str:
    """Markdown table of :func:`kernel_profile`'s result, largest first."""
    rows = sorted(prof["compiled"].items(), key=lambda kv: -kv[1]["cpu"])
    lines = [f"warm_up on an empty cache: {prof['total']:.1f} CPU-s, {len(rows)} functions, "
             f"{sum(len(v['signatures']) for _, v in rows)} compilations", "",
             "| function | CPU-s (own) | signatures |", "|---|---|---|"]
    lines += [f"| `{k}` | {v['cpu']:.2f} | {len(v['signatures'])} |" for k, v in rows]
    top = sorted(prof["passes"].items(), key=lambda kv: -kv[1])[:6]
    lines += ["", "compiler passes (CPU-s): " + ", ".join(f"{k} {v:.1f}" for k, v in top)]
    return "\n".join(lines)


def measure(trees: dict[str, Path], repeats: int, work: Path, colds: int = 1) -> dict[str, dict]:
    """Cold, warm and stage numbers of each source tree (label -> tree), the cold runs (each
    on a new, empty cache folder) and the warm runs interleaved (tree after tree in each
    repetition) so that a load changing over the minutes of the benchmark falls on all
    trees alike."""
    run = ["-m", "cli.flexsim", "run", MODEL]
    raw: dict[str, dict] = {label: {"warm": [], "integ": [], "helps": [], "st": [], "cold": []}
                            for label in trees}
    for k in range(colds):
        for label, src in trees.items():
            cache = work / f"numba-{label}" if k == colds - 1 else work / f"numba-{label}-{k}"
            raw[label]["cold"].append(_child(run + ["-o", str(work / f"{label}-cold.h5")], src,
                                             cache)[:2])
    for label, src in trees.items():
        r = raw[label]
        r["cold_wall"] = statistics.median(w for w, _ in r["cold"])
        r["cold_cpu"] = statistics.median(c for _, c in r["cold"])
        # the first run's helper process (flexsim/mbs/precompile.py) alone, on an empty cache: its
        # CPU time is the part of the cold CPU that a second core takes off the wall time
        r["helper_cpu"] = None
        if (src / "flexsim" / "mbs" / "precompile.py").is_file():
            code = "from flexsim.mbs.precompile import compile_rows; compile_rows()"
            r["helper_cpu"] = _child(["-c", code], src, work / f"numba-{label}-helper")[1]
    for k in range(repeats):
        for label, src in trees.items():
            cache, r = work / f"numba-{label}", raw[label]
            r["warm"].append(_child(run + ["-o", str(work / f"{label}-warm{k}.h5")], src, cache))
            r["integ"].append(_stats_cpu(work / f"{label}-warm{k}.h5"))
            r["helps"].append(_child(["-m", "cli.flexsim", "--help"], src, cache))
            _, _, out = _child([str(Path(__file__).resolve()), "--stages", MODEL,
                                str(work / f"{label}-stages.h5")], src, cache)
            r["st"].append(json.loads(out.strip().splitlines()[-1]))
            r["integ"].append((r["st"][-1]["/stats cpu_time"], r["st"][-1]["steps"]))
    results = {}
    for label, r in raw.items():
        st, warm, integ, helps = r["st"], r["warm"], r["integ"], r["helps"]
        results[label] = dict(
            cold_wall=r["cold_wall"], cold_cpu=r["cold_cpu"], helper_cpu=r["helper_cpu"],
            cold_runs=r["cold"],
            warm_wall=statistics.median(w for w, _, _ in warm),
            warm_cpu=statistics.median(c for _, c, _ in warm),
            warm_cpu_min=min(c for _, c, _ in warm),
            integ_cpu=min(c for c, _ in integ), integ_cpu_max=max(c for c, _ in integ),
            steps=integ[0][1], stage={key: min(s[key] for s in st) for key in st[0]},
            help_wall=statistics.median(w for w, _, _ in helps),
            help_cpu=statistics.median(c for _, c, _ in helps))
    return results


def export(rev: str, dest: Path) -> Path:
    """The tree of commit ``rev`` of this repository, unpacked into ``dest``."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True,
                          capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(dest, filter="data")
    return dest


def rows(r: dict) -> list[tuple[str, str]]:
    s = r["stage"]
    split = ", ".join(f"{k} {v:.2f}" for k, v in s.items() if k not in ("/stats cpu_time", "steps"))
    return [
        ("first `flexsim run` of the slider crank, empty numba cache (median)",
         f"{r['cold_wall']:.1f} s wall, {r['cold_cpu']:.1f} CPU-s"
         + (f" (of {len(r['cold_runs'])}: " + ", ".join(f"{w:.0f}/{c:.1f}" for w, c in r["cold_runs"])
            + " wall/CPU)" if len(r["cold_runs"]) > 1 else "") + ", "
         f"{r['cold_cpu'] - r['warm_cpu']:.1f} CPU-s of it compiling"
         + ("" if r.get("helper_cpu") is None else
            f"; of the CPU-s {r['helper_cpu']:.1f} in the helper process, "
            f"{r['cold_cpu'] - r['helper_cpu']:.1f} in the run's own (the longer of the two is "
            "the wall time of an idle 2-core machine)")),
        ("the same run warm (median)",
         f"{r['warm_wall']:.2f} s wall, {r['warm_cpu']:.2f} CPU-s (stages, CPU-s: {split})"),
        ("slider crank integration, `/stats` cpu_time (best, worst)",
         f"{r['integ_cpu']:.2f}-{r['integ_cpu_max']:.2f} CPU-s, {r['steps']} steps, "
         f"{1e3 * r['integ_cpu'] / r['steps']:.2f} ms/step"),
        ("`flexsim --help` (median)", f"{r['help_wall']:.2f} s wall, {r['help_cpu']:.2f} CPU-s"),
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", help="git revision to measure beside this checkout")
    ap.add_argument("--repeats", type=int, default=3, help="warm runs per tree (default 3)")
    ap.add_argument("--colds", type=int, default=1,
                    help="first runs per tree, each on a new empty cache (default 1)")
    ap.add_argument("--tree", type=Path, default=ROOT,
                    help="source tree measured as 'after' (default: this checkout), e.g. a "
                         "`git archive` export, so that editing the checkout cannot disturb a run")
    ap.add_argument("--stages", nargs=2, metavar=("MODEL", "OUT"), help=argparse.SUPPRESS)
    ap.add_argument("--kernels", action="store_true",
                    help="compile time per kernel of the slider crank on an empty numba cache "
                         "(no helper process), for this checkout and --before")
    ap.add_argument("--kernel-profile", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.stages:
        print(json.dumps(stages(*a.stages)))
        return 0
    if a.kernel_profile:
        print(json.dumps(kernel_profile(a.kernel_profile)))
        return 0
    if a.kernels:
        print(f"Machine: {machine()}\n")
        with tempfile.TemporaryDirectory(prefix="flexsim-kernels-") as tmp:
            work = Path(tmp)
            trees = {"before": export(a.before, work / "before")} if a.before else {}
            trees["after"] = a.tree.resolve()
            for label, src in trees.items():
                env = {"FLEXSIM_COMPILE_HELPER": "0"}
                wall, cpu, out = _child([str(Path(__file__).resolve()), "--kernel-profile", MODEL],
                                        src, work / f"numba-{label}", env)
                print(f"### {label} ({wall:.1f} s wall, {cpu:.1f} CPU-s process)\n")
                print(kernel_table(json.loads(out.strip().splitlines()[-1])) + "\n")
        return 0
    helper = os.environ.get("FLEXSIM_COMPILE_HELPER", "auto")
    print(f"Machine: {machine()}; FLEXSIM_COMPILE_HELPER={helper}\n")
    with tempfile.TemporaryDirectory(prefix="flexsim-startup-") as tmp:
        work = Path(tmp)
        trees = {"before": export(a.before, work / "before")} if a.before else {}
        trees["after"] = a.tree.resolve()
        results = measure(trees, a.repeats, work, a.colds)
    cols = list(results)
    print("| what | " + " | ".join(cols) + (" | ratio |" if len(cols) == 2 else " |"))
    print("|---" * (len(cols) + 1 + (len(cols) == 2)) + "|")
    table = {c: rows(results[c]) for c in cols}
    keys = ("cold_cpu", "warm_cpu", "integ_cpu", "help_cpu")
    for i, (what, _) in enumerate(table[cols[-1]]):
        line = f"| {what} | " + " | ".join(table[c][i][1] for c in cols)
        if len(cols) == 2:
            line += f" | {results['before'][keys[i]] / results['after'][keys[i]]:.1f} (CPU)"
        print(line + " |")
    print("| `fembs reduce` 67k-DOF tet10 bar, 12 modes | not measured here: "
          "`benchmarks/reduce.py` |" + (" |" * (len(cols) == 2)) + (" |" * (len(cols) - 1)))
    print("\n" + json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
