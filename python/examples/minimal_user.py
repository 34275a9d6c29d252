"""The smallest complete user: it dislikes left turns and corrects every path that has too many."""

import argparse

import lfc_user
from lfc_user.lattice import Lattice

parser = argparse.ArgumentParser()
lfc_user.add_user_arguments(parser)  # --run-id --map --downsample --seed --lattice, appended by the orchestrator
args = parser.parse_args()
lattice = Lattice.load(args.lattice)  # the run's lattice file: cells, primitives, footprints
mine = lattice.costs([1.0] * lattice.cells, [1, 4, 4, 4, 1.5, 1.5, 1.5])  # my w*, u*: S, L x3, R x3


def correct(task, presented, weights):
    best_cost, best = mine.shortest_path(task.start, task.goal)
    return best if mine.cost(presented) > best_cost * (1 + 1e-9) else None  # None: accept


lfc_user.serve(args.run_id, correct)
