"""``fembs info FILE [--check]``: summary of a SID file and its consistency check."""

from __future__ import annotations

import argparse
import math

from fembs_py.errors import FembsError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="SID file (.sid.h5, .h5 or .SID_FEM)")
    parser.add_argument("--check", action="store_true",
                        help="compare the redundant SID terms; exit 1 if a relation fails")
    parser.add_argument("--rtol", type=float, default=None,
                        help="relative tolerance of --check (default 1e-9)")
    add_layout_arguments(parser)


def add_layout_arguments(parser: argparse.ArgumentParser, prefix: str = "") -> None:
    """``--gr-layout`` and ``--ge-layout`` (``prefix`` e.g. ``"out-"`` for an output file)."""
    choices = ("axis", "mode") if prefix else ("axis", "mode", "auto")
    default = "axis" if prefix else "auto: the layout for which J/Gr resp. Ge/Cr holds"
    parser.add_argument(f"--{prefix}gr-layout", choices=choices, default=None,
                        help=f"column layout of Gr in an ASCII {prefix and 'output '}file, and of Ge "
                             f"unless --{prefix}ge-layout is given (axis: as FEMBS; default: "
                             f"{default})")
    parser.add_argument(f"--{prefix}ge-layout", choices=choices, default=None,
                        help=f"column layout of Ge in an ASCII {prefix and 'output '}file "
                             f"(default: that of --{prefix}gr-layout, else {default})")


def layouts(gr: str | None, ge: str | None, default: str = "auto") -> tuple[str, str]:
    """(Gr layout, Ge layout) from the two options: ``--gr-layout`` alone sets both."""
    gr = gr or default
    return gr, ge or gr


def _vector(v: np.ndarray) -> str:
    return " ".join(f"{x:13.6g}" for x in v)


def summary(sid, path: str, fmt: str, choices=()) -> str:
    """The text ``fembs info`` prints (SI units as the SID stores them).

    ``choices`` are the :class:`~fembs_py.sid.layout.LayoutChoice` of an ASCII file.
    """
    import numpy as np  # here: the command line's help needs no numpy

    lines = [f"file:            {path} ({fmt})"]
    lines += [f"columns of {c.describe()}" for c in choices]
    if sid.name:
        lines.append(f"body:            {sid.name}")
    if sid.comment:
        lines.append(f"comment:         {sid.comment}")
    lines.append(f"mass:            {sid.mass:.6g} kg")
    lines.append(f"centre of mass: {_vector(sid.center_of_mass)}   m")
    inertia = sid.inertia()
    lines.append("inertia about the frame origin [kg m^2]:")
    lines += ["                " + _vector(row) for row in inertia]
    try:
        freqs = sid.eigenfrequencies()
        how = "frequencies from Ke x = w^2 Me x"
    except np.linalg.LinAlgError:
        freqs = np.full(sid.nq, np.nan)
        how = "no frequencies: Me is not positive definite"
    lines.append(f"modes:           {sid.nq} ({how})")
    if sid.nq:
        width = max(len(s) for s in sid.ielastq)
        lines.append(f"  {'#':>3}  {'f [Hz]':>14}  {'name':<{width}}")
        lines += [f"  {k:>3}  {f:14.6g}  {name}"
                  for k, (f, name) in enumerate(zip(freqs, sid.ielastq), start=1)]
    lines.append(f"nodes:           {len(sid.nodes)}")
    width = max([4] + [len(n.name) for n in sid.nodes])
    lines.append(f"  {'name':<{width}}  {'x [m]':>12} {'y [m]':>12} {'z [m]':>12}")
    lines += [f"  {n.name:<{width}}  " + " ".join(f"{x:12.6g}" for x in n.position)
              for n in sid.nodes]
    extras = []
    if sid.surface is not None:
        extras.append(f"surface mesh ({len(sid.surface.points)} points)")
    if sid.load_cases:
        extras.append(f"{len(sid.load_cases)} load cases")
    if sid.validation:
        extras.append(f"validation table ({', '.join(sid.validation)})")
    if extras:
        lines.append("also:            " + "; ".join(extras))
    if sid.provenance:
        lines.append("provenance:")
        lines += [f"  {key}: {value}" for key, value in sid.provenance.items()]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from fembs_py.sid.check import DEFAULT_RTOL, check_consistency
    from fembs_py.sid.io import format_of, read_sid_layouts

    if args.rtol is not None and not (math.isfinite(args.rtol) and args.rtol > 0):
        raise FembsError(f"--rtol must be a positive relative tolerance, got {args.rtol}")
    fmt = format_of(args.file).label
    gr, ge = layouts(args.gr_layout, args.ge_layout)
    sid, choices = read_sid_layouts(args.file, gr_layout=gr, ge_layout=ge)
    print(summary(sid, args.file, fmt, choices))
    if not args.check:
        return 0
    report = check_consistency(sid, DEFAULT_RTOL if args.rtol is None else args.rtol)
    print()
    print(f"consistency check (relative tolerance {report.rtol:g}):")
    print(report.table())
    if report.ok:
        print("all applicable relations hold")
        return 0
    print(f"FAILED: {', '.join(r.name for r in report.failed)}")
    return 1
