"""The ``--jobs`` and ``--dask`` options of the commands that run in parallel (``accuracy``,
``compare``, ``batch``). Free of the back ends' imports, so building the parser stays cheap."""

from __future__ import annotations

import argparse
import re

from al5d_fw.parallel.backend import LOCAL, Parallel

ADDRESS = re.compile(r"^[a-z][a-z0-9+.-]*://\S+$")
"""A scheduler address: ``tcp://HOST:PORT`` (or another of dask's protocols, ``tls://...``)."""


def _jobs(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number >= 1")
    return int(text)


def _address(text: str) -> str:
    if text != LOCAL and not ADDRESS.match(text):
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected local or a scheduler address such as tcp://HOST:8786"
        )
    return text


def add_parallel_arguments(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--jobs N`` and ``--dask ADDRESS|local``."""
    parser.add_argument(
        "--jobs",
        type=_jobs,
        metavar="N",
        help="worker processes on this machine (default: one per core; 1: in this process); "
        "with --dask local, the local cluster's workers",
    )
    parser.add_argument(
        "--dask",
        type=_address,
        metavar="ADDRESS",
        help="run on a dask.distributed cluster: its scheduler (tcp://HOST:PORT) or 'local' "
        "for one started here (needs al5d-fw[dask]; docs/parallel.md)",
    )


def parallel_from_args(args: argparse.Namespace) -> Parallel:
    """The :class:`Parallel` of the options; ValueError for ``--jobs`` with a cluster's
    address (its workers are the cluster's)."""
    if args.dask not in (None, LOCAL) and args.jobs is not None:
        raise ValueError(f"--jobs does not apply to --dask {args.dask}: its workers are its own")
    return Parallel(jobs=args.jobs, dask=args.dask)
