"""``flexsim fmu MODEL -o model.fmu``: export a model as an FMI 2.0 co-simulation FMU."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="model file (TOML) with an [fmu] table")
    parser.add_argument("-o", "--output", help="FMU to write; default <model stem>.fmu beside the model")


def run(args: argparse.Namespace) -> int:
    from flexsim.fmu.export import build_fmu

    model = Path(args.model)
    out = Path(args.output) if args.output else model.with_suffix(".fmu")
    path = build_fmu(model, out)
    print(f"{path}: FMI 2.0 co-simulation FMU of {model.name} (docs/fmu.md)")
    return 0
