"""``flexsim report RESULTS``: one self-contained HTML page of a run."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("results", help="results file (.h5) written by 'flexsim run'")
    parser.add_argument("-o", "--output", help="HTML file (default: beside the results, x.results.h5 -> x.html)")
    parser.add_argument("--scale", type=float, default=1.0, metavar="S",
                        help="initial deformation scale of the 3D view (default: 1; adjustable in the page)")
    parser.add_argument("--model", default=None,
                        help="model file, if not the one named in the results (moved or renamed)")
    parser.add_argument("--max-frames", type=int, default=None, metavar="N",
                        help="at most N frames in the 3D animation (default: 5000, fewer if the size budget "
                             "asks)")


def run(args: argparse.Namespace) -> int:
    import math

    from flexsim.errors import FlexsimError
    from flexsim.report import write_report
    from flexsim.report.scene3d import MAX_FRAMES

    if not (math.isfinite(args.scale) and args.scale > 0.0):
        raise FlexsimError(f"--scale: expected a positive finite deformation scale, got {args.scale!r}")
    if args.max_frames is not None and args.max_frames < 2:
        raise FlexsimError(f"--max-frames: expected at least 2 frames, got {args.max_frames}")
    res = write_report(args.results, args.output, scale=args.scale, model_path=args.model,
                       max_frames=args.max_frames or MAX_FRAMES)
    what = f"{res.n_plots} plots, " + (f"{res.n_frames} animation frames" if res.n_frames else
                                       f"no 3D view ({res.scene_note})")
    print(f"wrote {res.output} ({res.size / 1e6:.1f} MB; {what}; run status {res.status})")
    return 0
