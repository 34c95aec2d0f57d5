"""``fembs convert IN OUT``: convert a SID file; formats from the suffixes."""

from __future__ import annotations

import argparse

from cli.fembs_info import add_layout_arguments, layouts


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", help="SID file to read (.sid.h5, .h5 or .SID_FEM)")
    parser.add_argument("output", help="SID file to write (.sid.h5, .h5 or .SID_FEM)")
    add_layout_arguments(parser)
    add_layout_arguments(parser, "out-")


def run(args: argparse.Namespace) -> int:
    from fembs_py.sid.io import check_sid_output, read_sid_layouts, write_sid

    # an unknown output suffix, the input itself or a file of another kind: refused before reading
    check_sid_output(args.output, {args.input: "the input SID file"})
    gr, ge = layouts(args.gr_layout, args.ge_layout)
    sid, choices = read_sid_layouts(args.input, gr_layout=gr, ge_layout=ge)
    for choice in choices:
        if choice.how != "given":
            print(f"read {args.input}: columns of {choice.describe()}")
    out_gr, out_ge = layouts(args.out_gr_layout, args.out_ge_layout, "axis")
    write_sid(args.output, sid, gr_layout=out_gr, ge_layout=out_ge)
    print(f"wrote {args.output} ({sid.nq} modes, {len(sid.nodes)} nodes)")
    return 0
