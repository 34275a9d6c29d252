#!/usr/bin/env python3
"""A lazy user: corrects the presented path only when it is clearly worse.

It has hidden preferences: cell weights from a weight grid file (``--weights``; write one with
``orchestrator preferences --seed S --out FILE``) and motion weights by turn direction
(``--motion straight,right,left``, default the paper's 1,1.5,4). For each presented path P it
compares C(P) with the best path P* under those weights: when C(P) >= (1 + threshold) C(P*)
(``--threshold``, default 0.10) it answers with P*, which is cheaper, so Assumption 1 holds;
otherwise it accepts P, even though P may not be optimal. It scores paths under the same
weights. Run it with

    orchestrator run --user-cmd "python python/examples/lazy_user.py --weights w.csv"
"""

from __future__ import annotations

import argparse
import sys
from typing import Dict, List, Tuple

import lfc_user
from lfc_user.grid import GridError, read_grid
from lfc_user.lattice import Lattice, LatticeFileError, PathError
from lfc_user.protocol import RequestError, Status


class LazyUser:
    """Hidden weights, a lattice, and the best paths found so far (by task)."""

    def __init__(self, lattice: Lattice, w: List[float], motion: Tuple[float, float, float], threshold: float):
        straight, right, left = motion
        u = [{"straight": straight, "left": left, "right": right}[p.class_] for p in lattice.primitives]
        self.lattice = lattice
        self.costs = lattice.costs(w, u)
        self.threshold = threshold
        self.best: Dict[Tuple[int, int], Tuple[float, List[int]]] = {}

    def optimum(self, start: int, goal: int) -> Tuple[float, List[int]]:
        key = (start, goal)
        if key not in self.best:
            try:
                self.best[key] = self.costs.shortest_path(start, goal)
            except PathError as e:
                raise RequestError(Status.INFEASIBLE, str(e)) from None
        return self.best[key]

    def cost_of(self, task: lfc_user.Task, path, slot: str) -> float:
        if len(path) == 0 or path[0] != task.start or path[-1] != task.goal:
            raise RequestError(Status.INVALID_VALUE, f"{slot}: expected a path from vertex {task.start} to vertex {task.goal}")
        try:
            return self.costs.cost(path)
        except PathError as e:
            raise RequestError(Status.INVALID_VALUE, f"{slot}: {e}") from None

    def correct(self, task: lfc_user.Task, presented, weights: lfc_user.Weights):
        cost = self.cost_of(task, presented, "slot 1 (PATH)")
        best_cost, best_path = self.optimum(task.start, task.goal)
        if cost >= (1.0 + self.threshold) * best_cost and cost > best_cost * (1.0 + 1e-9):
            print(
                f"lazy_user: iteration {task.iteration}: presented {cost:.3f} vs best {best_cost:.3f}: correcting",
                file=sys.stderr,
            )
            return best_path
        return None

    def score(self, tasks, paths):
        errors = []
        for i, (task, path) in enumerate(zip(tasks, paths)):
            best_cost, _ = self.optimum(task.start, task.goal)
            cost = self.cost_of(task, path, f"path {i}")
            if best_cost <= 0.0:  # only the empty path (start = goal) costs 0
                if cost > 0.0:
                    raise RequestError(Status.INVALID_VALUE, f"path {i}: task {task.start} -> {task.goal} costs 0 at best")
                errors.append(0.0)
            else:
                errors.append(cost / best_cost - 1.0)
        return errors


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", required=True, help="weight grid file of the hidden cell weights")
    parser.add_argument("--motion", default="1,1.5,4", help="hidden motion weights straight,right,left")
    parser.add_argument("--threshold", type=float, default=0.10, help="correct when C(P) >= (1 + this) C(P*)")
    lfc_user.add_user_arguments(parser)
    args = parser.parse_args()
    try:
        motion = tuple(float(x) for x in args.motion.split(","))
        if len(motion) != 3 or any(not (0.0 < x < float("inf")) for x in motion):
            raise ValueError
    except ValueError:
        parser.error(f"--motion {args.motion!r}: expected three numbers > 0, straight,right,left")
    if not args.threshold >= 0.0:
        parser.error(f"--threshold {args.threshold}: expected a number >= 0")
    try:
        lattice = Lattice.load(args.lattice)
        w = read_grid(args.weights, lattice.width, lattice.height)
    except (LatticeFileError, GridError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    user = LazyUser(lattice, w, motion, args.threshold)
    try:
        reason = lfc_user.serve(
            args.run_id,
            user.correct,
            user.score,
            info=f"lazy_user (python) threshold {args.threshold}",
            cells=lattice.cells,
            vertices=lattice.num_vertices,
        )
    except (ValueError, lfc_user.ServeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2 if isinstance(e, ValueError) else 1
    print(f"lazy_user: stopped ({reason})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
