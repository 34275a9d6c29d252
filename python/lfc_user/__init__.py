"""Write a user process for lfc-lattice in Python.

A user answers the orchestrator's CORRECT requests (here is the path the robot would take:
accept it or correct it) and, when it has a hidden truth, its SCORE requests. This package
speaks the protocol of ``docs/USER_PROTOCOL.md`` over iceoryx2 shared memory; you supply
``correct(task, presented, weights) -> path | None`` and, optionally,
``score(tasks, paths) -> errors``::

    import lfc_user

    def correct(task, presented, weights):
        return None  # accept every path

    lfc_user.main(correct)

and run it with ``orchestrator run --user-cmd "python my_user.py"``. ``lfc_user.lattice``
loads the lattice the vertex ids refer to from the run's lattice file (``--lattice PATH``,
appended by the orchestrator): poses, edges, costs and shortest paths, for users that
plan their own corrections, and ``lfc_user.grid`` reads weight grid files.
"""

from __future__ import annotations

import argparse
import sys
from typing import List, Optional

from .protocol import RequestError, Status, unsupported
from .server import (
    Responder,
    ServeError,
    CorrectFn,
    ScoreFn,
    Task,
    UserServer,
    Weights,
    add_user_arguments,
    serve,
)

__version__ = "0.1.0"

__all__ = [
    "CorrectFn",
    "RequestError",
    "Responder",
    "ServeError",
    "ScoreFn",
    "Status",
    "Task",
    "UserServer",
    "Weights",
    "add_user_arguments",
    "main",
    "serve",
    "unsupported",
]


def main(
    correct: CorrectFn,
    score: Optional[ScoreFn] = None,
    *,
    info: str = "lfc_user (python)",
    argv: Optional[List[str]] = None,
) -> None:
    """Parse the arguments the orchestrator appends, serve until SHUTDOWN, and exit 0.

    For a user with flags of its own, build an ``argparse`` parser, call
    :func:`add_user_arguments` on it and then :func:`serve` with ``args.run_id``.
    """
    parser = argparse.ArgumentParser(description=info)
    add_user_arguments(parser)
    args = parser.parse_args(argv)
    try:
        serve(args.run_id, correct, score, info=info)
    except ValueError as e:  # a bad --run-id
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    except ServeError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    sys.exit(0)
