"""``fembs reduce MESH [MESH ...]``: solid FE mesh -> Craig-Bampton -> SID file.

Several meshes are reduced as independent tasks (``--workers N`` / ``--scheduler ADDRESS``,
docs/distributed.md), each writing its SID beside its mesh (or into ``--output-dir``) and a
``<sid>.summary.txt``; a mesh that fails is reported and the others finish. With
``--variants FILE`` every mesh is reduced once per option set of the file
(``[variants.NAME]`` tables of reduce options over the command line's), into
``<mesh>-<NAME>.sid.h5``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from fembs_py.errors import FembsError


def add_arguments(p: argparse.ArgumentParser) -> None:
    from fembs_py.sid.io import formats  # the SID format registry (imports no numpy)

    p.add_argument("mesh", nargs="+", help="mesh file(s): .msh (gmsh 2.2/4.x), .inp (Abaqus), .bdf (Nastran); "
                   "several are reduced as independent tasks with the same options")
    p.add_argument("-o", "--output", help="SID file to write (default: MESH with .sid.h5 beside it; one mesh only)")
    p.add_argument("--output-dir", help="directory of the SID files of several meshes (default: beside each mesh)")
    p.add_argument("--variants", metavar="FILE",
                   help="TOML file of option sets, [variants.NAME] tables of reduce options (modes = 6, frm = "
                   "[\"tip\"], frame = \"root\", ...) over the command line's: each mesh is reduced once per "
                   "variant, as tasks, into MESH-NAME.sid.h5 (docs/distributed.md)")
    p.add_argument("--material", help="material for every element: steel|aluminium|titanium or E,NU,RHO "
                   "(in --units); default: the deck's sections/MAT1, else the mesh's 'material:<name>' groups")
    p.add_argument("--units", default="m-kg-s", choices=["m-kg-s", "mm-t-s", "mm-kg-ms"],
                   help="unit system of the mesh file, converted to SI at import (default m-kg-s); the SID is SI")
    sel = p.add_mutually_exclusive_group()
    sel.add_argument("--modes", type=int, help="number of elastic modes to keep (default 10)")
    sel.add_argument("--fmax", type=float, help="keep every elastic mode up to this frequency [Hz]")
    p.add_argument("--frame", default="free",
                   help="'free' (free-free modes, mean axes; default) or an interface name (clamped there)")
    p.add_argument("--coupling", action="append", default=[], metavar="[INTERFACE=]rbe2|rbe3",
                   help="interface coupling: rigid spider (rbe2, default) or distributing (rbe3); bare: the "
                   "default for interfaces without a deck coupling; INTERFACE=KIND for one (repeatable)")
    p.add_argument("--order", type=int, choices=[1, 2], help="element order: 1 tet4, 2 tet10 (default: the mesh's)")
    p.add_argument("--format", choices=[f.name for f in formats()],
                   help="output format (default from -o, else h5)")
    p.add_argument("--damping", type=float, default=0.0, help="modal damping ratio zeta for De (default 0)")
    p.add_argument("--nodes", type=int, default=0, metavar="N",
                   help="add N spread-out surface nodes as SID output nodes")
    # basis choice (issue 14.3): keep these two together
    p.add_argument("--basis", choices=["krylov", "hcb"], default="krylov",
                   help="interior basis: krylov (grown until the kept band has converged; default) or hcb "
                   "(classical Hurty-Craig-Bampton: static constraint modes + --fixed-modes N fixed-interface "
                   "normal modes, exactly; --modes then optional, default all)")
    p.add_argument("--fixed-modes", type=int, help="interior CB basis size (default max(30, 4 x modes)); with "
                   "--basis hcb the number of fixed-interface normal modes (required)")
    p.add_argument("--no-validate", action="store_true", help="skip the full-model validation")
    p.add_argument("--no-surface", action="store_true", help="do not store the surface mesh")
    p.add_argument("--frm", action="append", default=[], metavar="INTERFACE[:DIRS]",
                   help="add frequency-response modes for unit loads at INTERFACE (repeatable); DIRS a "
                   "comma-separated subset of x,y,z,rx,ry,rz (default all six)")
    p.add_argument("--cutoff", type=float, metavar="HZ",
                   help="keep FRMs up to HZ (default 5x the highest kept eigenfrequency)")
    p.add_argument("--frm-shift", type=float, metavar="HZ",
                   help="shift of the FRM solves (K - W^2 M) u = p, W = 2 pi HZ (default half the lowest "
                   "kept eigenfrequency)")
    p.add_argument("--geometric-stiffness", action="store_true",
                   help="add geometric stiffness (stress stiffening) of the unit load cases to the SID")
    from cli import _parallel

    _parallel.add_arguments(p, resume=False)
    from fembs_py.api import DAMPING, FRAME, NODES, UNITS

    p.set_defaults(frame=FRAME, units=UNITS, damping=DAMPING, nodes=NODES)  # fembs_py.reduce's defaults


def _output(args, mesh: str) -> str:
    """The SID file name, checked before any work (suffix, directory) so a run never fails at its end."""
    from fembs_py.reduction.pipeline import default_output
    from fembs_py.sid.io import check_sid_output, format_of

    if args.output is None:
        out = str(default_output(mesh, args.format or "h5"))
        if args.output_dir is not None:
            out = os.path.join(args.output_dir, os.path.basename(out))
    else:
        out = args.output
        fmt = format_of(out).name
        if args.format is not None and args.format != fmt:
            raise FembsError(f"--format {args.format} does not match the output name {args.output!r}")
    check_sid_output(out, {mesh: "the mesh file"})
    return out


def _plan(args, mesh: str, keys: tuple[str, ...] = ()) -> dict:
    """The checked plan of one reduction; messages spell the options ``keys`` (those a
    variants file gave) as its keys, the others as the command line's flags."""
    from fembs_py.api import flag_name, reduce_plan

    def spell(name: str) -> str:
        return name if name in keys else flag_name(name)

    if not os.path.isfile(mesh):
        from fembs_py.mesh.read import read_mesh

        read_mesh(mesh)  # raises the reader's 'no such mesh file' / 'is a directory' error
    # the one definition of the options, their defaults and checks (fembs_py.reduce uses it too)
    return reduce_plan(mesh, modes=args.modes, fmax=args.fmax, frame=args.frame, frm=args.frm,
                       geometric_stiffness=args.geometric_stiffness, material=args.material, units=args.units,
                       coupling=args.coupling, nodes=args.nodes, damping=args.damping, order=args.order,
                       fixed_modes=args.fixed_modes, cutoff=args.cutoff, frm_shift=args.frm_shift,
                       basis=args.basis, validate=not args.no_validate, surface=not args.no_surface, spell=spell)


def _variant_output(args, mesh: str, name: str) -> str:
    from fembs_py.api import variant_output
    from fembs_py.sid.io import check_sid_output

    out = str(variant_output(mesh, name, args.output_dir, args.format or "h5"))
    check_sid_output(out, {mesh: "the mesh file"})
    return out


def _jobs(args) -> list["ReduceJob"]:
    """Every mesh (under every variant), its output and options, checked before any reduction starts."""
    meshes = list(args.mesh)
    if args.output is not None and (len(meshes) > 1 or args.variants is not None):
        what = f"{len(meshes)} meshes are given" if len(meshes) > 1 else "--variants writes one per variant"
        raise FembsError(f"-o names one SID file but {what}: drop -o (each SID goes beside its mesh) or give "
                         "--output-dir DIR")
    if args.output_dir is not None and not os.path.isdir(args.output_dir):
        raise FembsError(f"--output-dir {args.output_dir!r}: no such directory")
    if args.variants is None:
        jobs = []
        for m in meshes:
            _plan(args, m)
            jobs.append(ReduceJob(m, _output(args, m)))
        return jobs
    from fembs_py.api import read_variants

    variants = read_variants(args.variants)  # unknown keys and wrong kinds of value, named, first
    jobs = []
    for m in meshes:
        for name, opts in variants.items():
            job = ReduceJob(m, _variant_output(args, m, name), name, tuple(opts.items()))
            try:
                _plan(with_variant(args, job), m, keys=tuple(opts))
            except FembsError as exc:
                raise FembsError(f"{args.variants} [variants.{name}]: {exc}") from None
            jobs.append(job)
    return jobs


def run(args) -> int:
    jobs = _jobs(args)
    twice = sorted({j.output for j in jobs if [k.output for k in jobs].count(j.output) > 1})
    if twice:
        raise FembsError(f"two meshes would write the same SID file {twice[0]!r}")
    if len(jobs) == 1 and args.variants is None and args.workers == 1 and args.scheduler is None:
        print(reduce_one(jobs[0], args, progress=sys.stderr.isatty()))
        return 0
    return _reduce_many(jobs, args)


@dataclass(frozen=True)
class ReduceJob:
    """One reduction of a batch: the mesh, where its SID goes and its variant's options."""

    mesh: str
    output: str
    variant: str | None = None
    options: tuple = ()  # (key, value) pairs of the variant's reduce options


#: reduce options whose command-line attribute says the opposite (--no-validate, --no-surface)
_NEGATED = {"validate": "no_validate", "surface": "no_surface"}


def with_variant(args, job: ReduceJob):
    """The parsed arguments with the job's variant options over them (``args`` itself without any)."""
    if not job.options:
        return args
    from fembs_py.api import merge_options

    options = dict(job.options)
    changed = dict(vars(args))
    counts = merge_options({"modes": args.modes, "fmax": args.fmax}, options)  # one replaces the other
    changed["modes"], changed["fmax"] = counts.get("modes"), counts.get("fmax")
    for key, value in options.items():
        if key in _NEGATED:
            changed[_NEGATED[key]] = not value
        elif key in ("frm", "coupling"):
            changed[key] = [value] if isinstance(value, str) else list(value or ())
        else:
            changed[key] = value
    return argparse.Namespace(**changed)


def reduce_task(item: tuple) -> str:
    """The task of one mesh: reduce, write the SID and ``<sid>.summary.txt``; the summary text."""
    job, args = item
    text = reduce_one(job, args, progress=False)
    from fembs_py.files import atomic_output

    with atomic_output(Path(job.output + ".summary.txt")) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")
    return text


def _reduce_many(jobs, args) -> int:
    import logging

    from batch_tasks import Parallel, TaskPool
    from batch_tasks.errors import TaskError
    from cli import _parallel
    from fembs_py.sid.errors import SIDError

    try:
        parallel = Parallel(**_parallel.options(args, FembsError))
    except TaskError as exc:
        raise FembsError(str(exc)) from None
    logging.getLogger("batch_tasks").setLevel(logging.INFO)
    plain = argparse.Namespace(**{k: v for k, v in vars(args).items() if not k.startswith("_")})
    with TaskPool(parallel, error=FembsError) as pool:
        outcomes = pool.map(reduce_task, [(j, plain) for j in jobs], errors=(FembsError, SIDError, OSError),
                            label="reduce")
    failed = 0
    for job, o in zip(jobs, outcomes):
        if o.ok:
            print(o.value)
            print(f"  (CPU {o.cpu_time:.3g} s on {o.machine}; summary {job.output}.summary.txt)")
        else:
            failed += 1
            print(f"fembs reduce: {job.mesh}" + (f" [variant {job.variant}]" if job.variant else "")
                  + f" FAILED: {o.error}")
    what = f"{len(jobs)} meshes" if args.variants is None else f"{len(jobs)} reductions ({len(args.mesh)} mesh(es) x variants)"
    print(f"fembs reduce: {what}, {len(jobs) - failed} reduced, {failed} failed")
    return 1 if failed else 0


def reduce_one(job: ReduceJob, args, progress: bool) -> str:
    """Reduce one mesh into ``job.output``; the summary the command prints."""
    from fembs_py.reduction.pipeline import peak_memory_mb, run_reduce

    args = with_variant(args, job)
    plan = _plan(args, job.mesh)
    opts = plan["options"]
    out = job.output
    t0 = time.perf_counter()

    def report(stage: str) -> None:
        if progress:
            sys.stderr.write(f"[{time.perf_counter() - t0:7.2f} s] {stage} ...\n")
            sys.stderr.flush()

    lines: list[str] = []
    say = lines.append
    res = run_reduce(job.mesh, **plan, output=out, progress=report)
    total = time.perf_counter() - t0
    red = res.reduction
    mesh = red.fe.mesh
    say(f"fembs reduce: {job.mesh}" + (f" [variant {job.variant}]" if job.variant else "") + f" -> {out}")
    say(f"  mesh      {mesh.n_nodes} nodes, {mesh.n_elements} tet{10 if mesh.order == 2 else 4}, "
          f"{red.fe.n_dofs} DOFs, mass {res.sid.mass:.6g} kg"
          + (f", {mesh.n_reoriented} element(s) reoriented" if mesh.n_reoriented else "")
          + ("" if args.units == "m-kg-s" else f" (read in {args.units}, SI here)"))
    say(f"  coupling  {red.coupling.kind}, interfaces " + ", ".join(i.name for i in red.coupling.interfaces))
    say(f"  frame     {red.frame}; CB basis ({opts.basis}) {red.coupling.n_boundary} constraint + "
          f"{len(red.cb.fixed_frequencies)} {'fixed-interface modes' if opts.basis == 'hcb' else 'interior vectors'}")
    kinds = res.frm.kinds if res.frm is not None else ("eigen",) * red.nq
    say(f"  modes     {red.nq}" + (f" ({res.frm.n_frm} frequency-response modes)" if res.frm else ""))
    rep = res.validation
    say(f"  {'mode':>4} {'kind':<5} {'f [Hz]':>12} {'full FE [Hz]':>13} {'rel. err':>9}")
    for k, f in enumerate(red.frequencies):
        if rep is not None and k < len(rep.f_full):
            say(f"  {k + 1:4d} {kinds[k]:<5} {f:12.6g} {rep.f_full[k]:13.6g} {rep.frequency_error[k]:9.1e}")
        else:
            say(f"  {k + 1:4d} {kinds[k]:<5} {f:12.6g} {'-':>13} {'-':>9}")
    if res.frm is not None:
        say("  " + res.frm.table().replace("\n", "\n  "))
    if args.geometric_stiffness:
        cases = res.sid.load_cases
        kinds_lc = sorted({c.kind for c in cases})
        say(f"  geometric stiffness: {len(cases)} unit load cases ("
              + ", ".join(f"{sum(c.kind == k for c in cases)} {k}" for k in kinds_lc) + ")")
    if rep is None and not args.no_validate:
        say(f"  validation: {res.sid.provenance.get('validation', 'not validated')}")
    if rep is not None:
        import numpy as np

        e = np.abs(rep.static_error)
        worst = int(np.argmax(e))
        say(f"  static deflection at interfaces: max rel. error {e.max():.2e} ({rep.cases[worst]}), "
              f"median {np.median(e):.2e}  (details: fembs validate)")
        if e.max() > 0.01 and res.frm is None:
            say("  (eigenmodes alone miss the local and axial deflection at the interfaces; "
                  "--frm INTERFACE adds frequency-response modes that restore it)")
    say(f"  {'stage':<26} {'time [s]':>9}")
    for name, t in res.timings.items():
        say(f"  {name:<26} {t:9.3f}")
    say(f"  {'total':<26} {total:9.3f}")
    fac = red.cb.factor
    solver = fac.backend + ("" if fac.memory_mb is None else f", K_ii factor {fac.memory_mb:.0f} MB")
    say(f"  peak memory {peak_memory_mb():.0f} MB  (sparse solver: {solver})")
    return "\n".join(lines)
