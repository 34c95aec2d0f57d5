"""``fembs``: the preprocessor's command line."""

from __future__ import annotations

import sys
from typing import Sequence

from ._dispatch import run_main

SUBCOMMANDS = {
    "info": ("cli.fembs_info", "summarize a SID file (mass, inertia, modes, nodes; --check)"),
    "convert": ("cli.fembs_convert", "convert a SID file between .sid.h5 and .SID_FEM"),
    "mesh": ("cli.fembs_mesh", "build a shipped example mesh with gmsh"),
    "reduce": ("cli.fembs_reduce", "reduce a solid FE mesh to a SID flexible body"),
    "validate": ("cli.fembs_validate", "compare a SID with its full FE model"),
}


def main(argv: Sequence[str] | None = None) -> int:
    from fembs_py import __version__
    from fembs_py.errors import FembsError
    from fembs_py.sid.errors import SIDError

    return run_main("fembs", "Open FE-to-SID preprocessor.", SUBCOMMANDS,
                    (FembsError, SIDError), __version__, argv)


def console_main() -> int:
    """The ``fembs`` console script (and ``python -m cli.fembs``): :func:`main` on the process's
    own command line, its exit without the collector's passes
    (:func:`fembs_py.process_exit.last_job`; ``main`` itself leaves a caller's collector alone)."""
    from fembs_py.process_exit import last_job

    return last_job(main)


if __name__ == "__main__":
    sys.exit(console_main())
