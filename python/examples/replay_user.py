#!/usr/bin/env python3
"""A replay user: answers each CORRECT with the answer recorded for that iteration.

Every run records the user's answers in ``answers/<trial>.jsonl`` of its output folder (one
JSON object a line: ``iteration``, ``task``, ``presented``, ``answer`` = accept / correct /
malformed, ``path``). Given such a file (``--answers``), this user gives the same answers
again, so a session with a real person can be replayed exactly: run the orchestrator with the
same configuration and seed, and the trial learns the same weights. It has no hidden truth:
SCORE gets UNSUPPORTED. A presented path that differs from the recorded one means the replay
has diverged: it is reported on stderr, and with ``--strict`` answered with an error.

    orchestrator run --seed 7 --user-cmd "python python/examples/replay_user.py --answers out/answers/run-run-0.jsonl"
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Dict

import lfc_user
from lfc_user.protocol import RequestError, Status


def load_answers(path: str) -> Dict[int, dict]:
    """The recorded answers by iteration; ValueError naming the file and line."""
    answers: Dict[int, dict] = {}
    with open(path, encoding="utf-8") as f:
        for line_no, line in enumerate(f, start=1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                k = int(rec["iteration"])
                task = [int(v) for v in rec["task"]]
                presented = [int(v) for v in rec["presented"]]
                answer = str(rec["answer"])
                path_ = [int(v) for v in rec.get("path", [])]
            except (ValueError, KeyError, TypeError) as e:
                raise ValueError(
                    f"{path}:{line_no}: expected a JSON object with iteration, task, presented, answer and path ({e})"
                ) from None
            if answer not in ("accept", "correct", "malformed") or len(task) != 2:
                raise ValueError(f"{path}:{line_no}: answer {answer!r} with task {task}: expected accept, correct or malformed and [start, goal]")
            answers[k] = {"task": task, "presented": presented, "answer": answer, "path": path_}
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
