"""``flexsim beam-sid model.toml NAME -o beam.sid.h5``: write the SID of a beam body."""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="model file (TOML)")
    parser.add_argument("name", help="name of a type = \"beam\" body under [bodies]")
    parser.add_argument("-o", "--output", help="SID file to write (.sid.h5 or .SID_FEM); "
                        "default <NAME>.sid.h5 beside the model")


def _inputs(path: Path, bodies) -> dict:
    """The model file and the SID and mesh files its bodies name (relative to the model)."""
    inputs = {path: "the model file"}
    for name, table in (bodies.items() if isinstance(bodies, dict) else ()):
        for key in ("sid", "mesh"):
            value = table.get(key) if isinstance(table, dict) else None
            if isinstance(value, str) and value:
                inputs[path.parent / value] = f"the {key.upper() if key == 'sid' else key} file of body {name!r}"
    return inputs


def run(args: argparse.Namespace) -> int:
    from fembs_py.sid.io import check_sid_output, write_sid
    from flexsim.beam.parse import parse_beam_body
    from flexsim.errors import ModelFileError

    path = Path(args.model)
    try:
        with open(path, "rb") as fh:
            model = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"not valid TOML ({exc})", path) from None
    except OSError as exc:
        raise ModelFileError(f"cannot read the model file ({exc.strerror})", path) from None
    bodies = model.get("bodies", {})
    key = f"bodies.{args.name}"
    if not isinstance(bodies, dict) or args.name not in bodies:
        names = sorted(bodies) if isinstance(bodies, dict) else []
        raise ModelFileError(f"no body {args.name!r}; the file has {names}", path, key)
    table = bodies[args.name]
    if not isinstance(table, dict) or table.get("type") != "beam":
        raise ModelFileError("expected a body with type = \"beam\"", path, f"{key}.type")
    sim = model.get("simulation", {})
    default_so = sim.get("second_order") if isinstance(sim, dict) else None
    if default_so is not None and not isinstance(default_so, bool):
        raise ModelFileError(f"expected true or false, got {default_so!r}", path, "simulation.second_order")
    body = parse_beam_body(table, path=path, key=key, second_order=default_so)
    out = Path(args.output) if args.output else path.parent / f"{args.name}.sid.h5"
    check_sid_output(out, _inputs(path, bodies))
    write_sid(out, body.sid)
    freqs = ", ".join(f"{m.label} {f:.6g} Hz" for m, f in zip(body.modes, body.sid.validation["frequency_hz"]))
    print(f"{out}: beam {args.name!r}, mass {body.sid.mass:.6g} kg, {body.sid.nq} modes ({freqs}), "
          f"nodes {', '.join(body.frame_names)}, second order {'on' if body.second_order else 'off'}")
    return 0
