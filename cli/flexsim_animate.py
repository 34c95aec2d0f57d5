"""``flexsim animate RESULTS``: write an animation (GLB, PVD or OBJ) and a preview PNG."""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from flexsim.animation.defaults import DEFAULT_EPSILON_FACTOR, DEFAULT_POISSON

    parser.add_argument("results", help="results file (HDF5) written by 'flexsim run'")
    parser.add_argument("--scale", type=float, default=1.0, metavar="K",
                        help="also draw the bodies with their deformation scaled by K (default: 1, none)")
    parser.add_argument("--placement", choices=("beside", "over"), default="beside",
                        help="exaggerated copy beside the in-scale scene or over it (default: beside)")
    parser.add_argument("--format", dest="fmt", choices=("glb", "pvd", "obj"), default="glb",
                        help="glb: one glTF binary (browsers, Blender); pvd: ParaView series; "
                             "obj: OBJ sequence (default: glb)")
    parser.add_argument("-o", "--output", default=None,
                        help="output file (glb, pvd) or directory (obj); default beside the results")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--frames", type=int, default=None, metavar="N",
                       help="N frames evenly over the recorded time")
    group.add_argument("--fps", type=float, default=None, metavar="F",
                       help="F frames per second of simulated time")
    parser.add_argument("--model", default=None,
                        help="model file, if not the one named in the results (moved or renamed)")
    parser.add_argument("--poisson", type=float, default=DEFAULT_POISSON,
                        help=f"Poisson ratio of the Kelvinlet interpolation (default: {DEFAULT_POISSON})")
    parser.add_argument("--epsilon-factor", type=float, default=DEFAULT_EPSILON_FACTOR,
                        help="Kelvinlet radius / reach of the SID nodes (fill distance or node spacing, "
                             f"the larger; default: {DEFAULT_EPSILON_FACTOR})")
    parser.add_argument("--panels", type=int, default=4, help="frames in the preview image (default: 4)")


def check_arguments(args: argparse.Namespace) -> None:
    """Reject option values no animation can use, naming the option."""
    import math

    from flexsim.errors import FlexsimError

    checks = [
        ("--scale", args.scale, args.scale > 0.0 and math.isfinite(args.scale),
         "a positive finite deformation scale"),
        ("--frames", args.frames, args.frames is None or args.frames >= 1, "at least 1 frame"),
        ("--fps", args.fps, args.fps is None or (args.fps > 0.0 and math.isfinite(args.fps)),
         "a positive number of frames per second"),
        ("--panels", args.panels, args.panels >= 1, "at least 1 panel"),
        ("--poisson", args.poisson, -1.0 < args.poisson < 0.5,
         "a Poisson ratio in (-1, 0.5) (0.5 makes the Kelvinlet singular)"),
        ("--epsilon-factor", args.epsilon_factor,
         args.epsilon_factor > 0.0 and math.isfinite(args.epsilon_factor), "a positive finite factor"),
    ]
    for option, value, ok, want in checks:
        if not ok:
            raise FlexsimError(f"{option}: expected {want}, got {value!r}")


#: Names an OBJ sequence directory holds (``flexsim.animation.export_obj``).
OBJ_ENTRIES = ("frame_*.obj", "scene.mtl", "times.csv")


def _model_inputs(results: Path, model: str | None) -> dict:
    """The model file named by the results (or ``--model``) and the files it reads."""
    import h5py

    import flexsim
    from flexsim.api import model_inputs

    path = Path(model) if model else None
    if path is None:
        try:
            with h5py.File(results, "r") as f:
                stored = f.attrs.get("model_path", "")
        except OSError:
            return {}  # not a results file: animate says so
        stored = stored.decode() if isinstance(stored, bytes) else str(stored)
        if not stored:
            return {}
        path = Path(stored) if Path(stored).is_absolute() else results.parent / stored
    if not path.is_file():
        return {}
    from fembs_py.sid.errors import SIDError
    from flexsim.errors import FlexsimError

    try:
        return model_inputs(flexsim.load(path).spec)
    except (FlexsimError, SIDError, OSError):  # a broken model is reported by animate itself
        return {path: "the model file"}


def check_outputs(args: argparse.Namespace) -> None:
    """Every file or directory ``animate`` would write obeys the output rule: none is an
    input of the command (the results, the model, its SID and mesh files), none replaces
    a file or directory of another kind (``fembs_py.files.check_output_path``)."""
    from flexsim.animation.animate import default_output, preview_path
    from flexsim.results import PNG_SIGNATURE, check_output_path

    results = Path(args.results)
    out = Path(os.path.abspath(args.output)) if args.output else default_output(results, args.fmt)
    if args.output:
        args.output = str(out)  # '-o .' names the directory, not an empty file name
    outputs = []
    if args.fmt == "glb":
        outputs.append((out, "glTF animation (.glb)", dict(suffixes=(".glb",), signature=b"glTF")))
    elif args.fmt == "pvd":
        outputs.append((out, "ParaView collection (.pvd)", dict(suffixes=(".pvd",), signature=b"<?xml")))
        outputs.append((out.with_name(out.stem + "_vtu"), "VTU directory of a ParaView collection",
                        dict(directory=True, entries=("*.vtu",))))
    else:
        outputs.append((out, "OBJ sequence directory", dict(directory=True, entries=OBJ_ENTRIES)))
    outputs.append((preview_path(out), "preview (.png)", dict(suffixes=(".png",), signature=PNG_SIGNATURE)))
    inputs = {results: "the results file"}
    if args.model:
        inputs[Path(args.model)] = "the model file"
    if any(path.exists() for path, _, _ in outputs):  # only an existing path can be an input
        inputs = {**_model_inputs(results, args.model), **inputs}
    for path, what, rule in outputs:
        check_output_path(path, what, inputs=inputs, make_parents=True, **rule)


def run(args: argparse.Namespace) -> int:
    from flexsim.animation.animate import animate

    check_arguments(args)
    check_outputs(args)

    res = animate(args.results, fmt=args.fmt, output=args.output, scale=args.scale,
                  placement=args.placement, frames=args.frames, fps=args.fps, model_path=args.model,
                  poisson=args.poisson, epsilon_factor=args.epsilon_factor, panels=args.panels)
    kinds = {"rigid": "rigid shape", "surface": "exact modes", "kelvinlet": "Kelvinlet-interpolated",
             "nodes": "hull of SID nodes"}
    print(f"wrote {res.output} ({res.n_frames} frames, t = {res.time[0]:g} .. {res.time[1]:g} s)")
    for label, source in res.bodies:
        print(f"  {label}: {kinds.get(source, source)}")
    print(f"preview {res.preview}")
    return 0
