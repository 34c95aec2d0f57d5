"""Shared machinery of the two command lines: subcommand registry and error handling.

Each subcommand lives in its own module ``cli.<tool>_<name>`` that defines
``add_arguments(parser)`` and ``run(args) -> int``. Modules are imported only
when their subcommand runs, so ``fembs info`` never pulls gmsh.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from typing import Sequence


def build_parser(prog: str, description: str, subcommands: dict[str, str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in subcommands.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            p.set_defaults(_missing=True)
            continue
        mod.add_arguments(p)
    return parser


def run_main(
    prog: str,
    description: str,
    subcommands: dict[str, tuple[str, str]],
    known_errors: tuple[type[BaseException], ...],
    version: str,
    argv: Sequence[str] | None = None,
) -> int:
    """Parse ``argv``, run the subcommand and map known errors to exit code 1."""
    parser = build_parser(prog, description, subcommands)
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format=f"{prog}: %(levelname)s: %(message)s",
    )
    if args.version:
        print(f"{prog} {version}")
        return 0
    if args.command is None:
        parser.print_help()
        return 2
    if getattr(args, "_missing", False):
        print(f"{prog}: error: '{args.command}' is not available in this installation", file=sys.stderr)
        return 2
    mod = importlib.import_module(args._module)
    try:
        return int(mod.run(args) or 0)
    except known_errors as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
