"""``fembs convert IN OUT``: convert a SID file; formats from the suffixes."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", help="SID file to read (.sid.h5, .h5 or .SID_FEM)")
    parser.add_argument("output", help="SID file to write (.sid.h5, .h5 or .SID_FEM)")
    parser.add_argument("--gr-layout", choices=("axis", "mode"), default="axis",
                        help="Gr/Ge column layout of the ASCII input (default: axis, as FEMBS)")
    parser.add_argument("--out-gr-layout", choices=("axis", "mode"), default="axis",
                        help="Gr/Ge column layout of an ASCII output (default: axis)")


def run(args: argparse.Namespace) -> int:
    from fembs_py.sid.io import check_sid_output, read_sid, write_sid

    # an unknown output suffix, the input itself or a file of another kind: refused before reading
    check_sid_output(args.output, {args.input: "the input SID file"})
    sid = read_sid(args.input, gr_layout=args.gr_layout)
    write_sid(args.output, sid, gr_layout=args.out_gr_layout)
    print(f"wrote {args.output} ({sid.nq} modes, {len(sid.nodes)} nodes)")
    return 0
