"""``flexsim``: the simulator's command line."""

from __future__ import annotations

import sys
from typing import Sequence

from ._dispatch import run_main

SUBCOMMANDS = {
    "run": ("cli.flexsim_run", "simulate a model file and write results"),
    "plot": ("cli.flexsim_plot", "plot the signals of a results file to PNG"),
    "beam-sid": ("cli.flexsim_beam_sid", "write the SID of a beam body of a model"),
    "animate": ("cli.flexsim_animate", "animate a results file (PVD, GLB, OBJ)"),
    "study": ("cli.flexsim_study", "speed/accuracy studies: precision, stability, modes"),
    "fmu": ("cli.flexsim_fmu", "export a model as an FMI 2.0 co-simulation FMU"),
    "report": ("cli.flexsim_report", "one self-contained HTML page of a results file"),
    "sweep": ("cli.flexsim_sweep", "run a model over a grid of parameter values (--set KEY=V1,V2,...)"),
}


def main(argv: Sequence[str] | None = None) -> int:
    from fembs_py.sid.errors import SIDError
    from flexsim import __version__
    from flexsim.errors import FlexsimError

    return run_main("flexsim", "Flexible multibody simulator.", SUBCOMMANDS,
                    (FlexsimError, SIDError), __version__, argv)


def console_main() -> int:
    """The ``flexsim`` console script (and ``python -m cli.flexsim``): :func:`main` on the process's
    own command line, its exit without the collector's passes
    (:func:`fembs_py.process_exit.last_job`; ``main`` itself leaves a caller's collector alone)."""
    from fembs_py.process_exit import last_job

    return last_job(main)


if __name__ == "__main__":
    sys.exit(console_main())
