"""``--workers`` / ``--scheduler`` / ``--resume``: the options of every command that runs tasks.

Shared by ``flexsim study``, ``flexsim sweep`` and ``fembs reduce`` (docs/distributed.md).
"""

from __future__ import annotations

import argparse
import logging


def add_arguments(p: argparse.ArgumentParser, *, resume: bool = True) -> None:
    """Add the options to a subcommand's parser."""
    g = p.add_argument_group("parallel runs (Dask distributed; docs/distributed.md)")
    where = g.add_mutually_exclusive_group()
    where.add_argument("--workers", nargs="?", type=int, const=None, default=1, metavar="N",
                       help="run the tasks on a LocalCluster of N single-threaded worker processes "
                       "(bare --workers: one per core; default 1: in this process, one after the other)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the tasks on a running Dask cluster, e.g. tcp://10.0.0.5:8786 (the files must "
                       "be on a file system the workers see, under the same paths)")
    if resume:
        g.add_argument("--resume", action="store_true",
                       help="reuse the runs an interrupted call finished (its per-run cache in the output "
                       "directory) and run only the others")


def options(args, error: type[Exception]) -> dict:
    """``workers`` / ``scheduler`` of the parsed arguments (checked; ``error`` names the option).

    When a cluster is used the dashboard address is shown (the ``batch_tasks`` logger at
    INFO) and Dask's own INFO lines are not (unless ``-vv``).
    """
    workers = args.workers
    if workers is not None and workers < 1:
        raise error(f"--workers: expected a number of workers >= 1 (or bare --workers: one per core), got {workers}")
    if args.scheduler is not None and not args.scheduler.strip():
        raise error("--scheduler: expected an address like tcp://10.0.0.5:8786, got an empty string")
    if args.scheduler is not None or workers != 1:
        logging.getLogger("batch_tasks").setLevel(logging.INFO)
        # Dask sets its loggers to INFO when imported: its start-up chatter only with -vv.
        import distributed  # noqa: F401

        if getattr(args, "verbose", 0) < 2:
            logging.getLogger("distributed").setLevel(logging.WARNING)
    return {"workers": workers, "scheduler": args.scheduler}
