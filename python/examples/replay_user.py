#!/usr/bin/env python3
"""A replay user: answers each CORRECT with the answer recorded for that iteration.

Every run records the user's answers in ``answers/<trial>.jsonl`` of its output folder (one
JSON object a line: ``iteration``, ``task``, ``presented``, ``answer`` = accept / correct /
malformed / timed-out, ``path``). Given such a file (``--answers``), this user gives the same answers
again, so a session with a real person can be replayed exactly: run the orchestrator with the
same configuration and seed, and the trial learns the same weights. It has no hidden truth:
SCORE gets UNSUPPORTED; a correction the orchestrator rejected then is answered with an error
now, which the trial takes as the same rejection. A presented path that differs from the recorded one means the replay
has diverged: it is reported on stderr, and with ``--strict`` answered with an error.

    orchestrator run --seed 7 --user-cmd "python python/examples/replay_user.py --answers out/answers/run-run-0.jsonl"
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any, Dict, List

import lfc_user
from lfc_user.protocol import RequestError, Status


def _ids(value: Any, what: str) -> List[int]:
    if not isinstance(value, list) or any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in value):
        raise ValueError(f"{what}: expected a list of vertex ids")
    return value


def load_answers(path: str) -> Dict[int, Dict[str, Any]]:
    """The recorded answers by iteration; ValueError naming the file and line."""
    answers: Dict[int, Dict[str, Any]] = {}
    with open(path, encoding="utf-8") as f:
        for line_no, line in enumerate(f, start=1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                if not isinstance(rec, dict):
                    raise ValueError("not a JSON object")
                k = rec["iteration"]
                if isinstance(k, bool) or not isinstance(k, int) or k < 1:
                    raise ValueError(f"iteration {k!r}: expected a whole number >= 1")
                task = _ids(rec["task"], "task")
                if len(task) != 2:
                    raise ValueError(f"task {task}: expected [start, goal]")
                answer = rec["answer"]
                if answer not in ("accept", "correct", "malformed", "timed-out"):
                    raise ValueError(f"answer {answer!r}: expected accept, correct, malformed or timed-out")
                entry = {
                    "task": task,
                    "presented": _ids(rec["presented"], "presented"),
                    "answer": answer,
                    "path": _ids(rec.get("path", []), "path"),
                    "outcome": str(rec.get("outcome", "")),
                }
            except (ValueError, KeyError, TypeError) as e:
                raise ValueError(
                    f"{path}:{line_no}: expected a JSON object with iteration, task, presented, answer and path ({e})"
                ) from None
            if k in answers:
                raise ValueError(f"{path}:{line_no}: iteration {k} is recorded twice")
            answers[k] = entry
    return answers


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--answers", required=True, help="answers/<trial>.jsonl of a recorded run")
    parser.add_argument("--strict", action="store_true", help="answer an error when the presented path differs")
    lfc_user.add_user_arguments(parser)
    args = parser.parse_args()
    try:
        answers = load_answers(args.answers)
    except (OSError, ValueError) as e:
        print(f"error: --answers {args.answers}: {e}", file=sys.stderr)
        return 2

    def correct(task: lfc_user.Task, presented, weights):
        rec = answers.get(task.iteration)
        if rec is None:
            raise RequestError(Status.FAILED, f"no answer recorded for iteration {task.iteration} in {args.answers}")
        if rec["task"] != [task.start, task.goal]:
            raise RequestError(
                Status.INVALID_VALUE,
                f"iteration {task.iteration} presents task {task.start} -> {task.goal}; the recording has {rec['task'][0]} -> {rec['task'][1]}",
            )
        if list(presented) != rec["presented"]:
            message = f"iteration {task.iteration}: the presented path differs from the recorded one (the replay has diverged)"
            if args.strict:
                raise RequestError(Status.INVALID_VALUE, message)
            print(f"replay_user: {message}", file=sys.stderr)
        if rec["answer"] == "accept":
            return None
        if rec["answer"] == "malformed":
            raise RequestError(Status.FAILED, f"iteration {task.iteration}: the recorded answer was malformed")
        if rec["answer"] == "timed-out":
            # the person gave no answer in time then: the same skip now
            raise RequestError(Status.NO_ANSWER, f"iteration {task.iteration}: no answer was given in time")
        if rec["outcome"].startswith("rejected"):
            # Rejected then, perhaps by a check this replay cannot repeat (the recorded user's
            # own score): an error has the same effect on the trial, a rejection.
            raise RequestError(Status.INVALID_VALUE, f"iteration {task.iteration}: recorded as {rec['outcome']}")
        return rec["path"]

    try:
        reason = lfc_user.serve(args.run_id, correct, None, info=f"replay_user (python) {len(answers)} answers")
    except (ValueError, lfc_user.ServeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2 if isinstance(e, ValueError) else 1
    print(f"replay_user: stopped ({reason})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
