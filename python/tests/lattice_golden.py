"""Plan tasks with lfc_user.lattice for tests/tests/lattice_file.rs (not a unittest module).

    python lattice_golden.py CASES.json OUT.json

CASES.json: ``{"lattice": PATH, "cases": [{"w": [...], "u": [...], "tasks": [[start, goal], ...]}]}``.
OUT.json gets, per case, the path and the cost's IEEE-754 bits (an integer) of every task
(``null`` for no path), the loaded lattice's edges ``[from, to, primitive]``, and every footprint with the bits of
its lengths, so that the Rust test compares bit for bit.
"""

import json
import struct
import sys
import time

from lfc_user.lattice import Lattice, PathError


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def main():
    with open(sys.argv[1], encoding="utf-8") as f:
        spec = json.load(f)
    t = time.perf_counter()
    lat = Lattice.load(spec["lattice"])
    load_s = time.perf_counter() - t
    cases = []
    for case in spec["cases"]:
        costs = lat.costs(case["w"], case["u"])
        out = []
        for start, goal in case["tasks"]:
            try:
                cost, path = costs.shortest_path(start, goal)
                out.append({"path": path, "cost_bits": bits(cost)})
            except PathError:
                out.append(None)
        cases.append(out)
    footprints = [
        {
            "start_heading": fp.start_heading,
            "primitive": fp.primitive,
            "end": list(fp.end),
            "end_heading": fp.end_heading,
            "cells": [[c, r, bits(phi)] for c, r, phi in fp.cells],
            "time_bits": bits(fp.travel_time),
        }
        for fp in lat.footprints
    ]
    result = {
        "load_s": load_s,
        "edges": lat.num_edges,
        "out": [[v, t, l] for v, edges in enumerate(lat.out) for t, l in edges],
        "times_bits": [bits(t) for t in lat.times],
        "footprints": footprints,
        "cases": cases,
    }
    with open(sys.argv[2], "w", encoding="utf-8") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main()
