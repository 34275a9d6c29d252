"""The Python lattice against the Rust planner: same edges, same shortest-path costs.

The comparisons run the real ``orchestrator`` binary (``$LFC_ORCHESTRATOR``, else
``target/release/orchestrator`` of the checkout); without it they skip, except under
``CI=true``, where a missing binary fails.
"""

import json
import math
import os
import random
import subprocess
import tempfile
import unittest
from pathlib import Path

from lfc_user.lattice import HEADINGS, CostMap, Lattice, MapError, PathError, footprint, paper_primitives

ROOT = Path(__file__).resolve().parents[2]


def orchestrator():
    path = Path(os.environ.get("LFC_ORCHESTRATOR", ROOT / "target" / "release" / "orchestrator"))
    if path.exists():
        return str(path)
    if os.environ.get("CI") == "true":
        raise AssertionError(f"{path} is missing (CI=true): build it with `cargo build --release --workspace --bins`")
    raise unittest.SkipTest(f"{path} is missing: build it to compare with the Rust planner")


class Geometry(unittest.TestCase):
    def test_cell_lengths_sum_to_the_primitive_length_at_every_heading(self):
        for prim in paper_primitives():
            for heading in range(HEADINGS):
                f = footprint(prim, heading)
                self.assertAlmostEqual(sum(c[2] for c in f.cells), prim.length, delta=1e-9)
                self.assertTrue(all(c[2] > 1e-12 for c in f.cells))

    def test_right_turns_mirror_left_turns(self):
        prims = paper_primitives()
        for left, right in zip(prims[1:4], prims[4:7]):
            self.assertEqual((right.left, right.forward, right.quarter_turns), (-left.left, left.forward, -left.quarter_turns))
            self.assertEqual(right.length, left.length)

    def test_path_cost_and_errors(self):
        lat = Lattice(CostMap.load("campus"))
        ec = lat.costs([1.0] * lat.cells, [1.0] * 7)
        start = next(v for v in range(lat.num_vertices) if lat.out[v])
        target, l = lat.out[start][0]
        self.assertAlmostEqual(ec.cost([start, target]), 2 * lat.times[l], delta=1e-12)
        with self.assertRaises(PathError):
            lat.path_cost([start, start], ec.w, ec.u)
        with self.assertRaises(PathError):
            lat.path_cost([lat.num_vertices], ec.w, ec.u)


class Maps(unittest.TestCase):
    def test_moving_ai_files_are_read_as_the_rust_planner_reads_them(self):
        with tempfile.TemporaryDirectory() as d:
            def load(name, text):
                path = os.path.join(d, name)
                with open(path, "w", newline="") as f:
                    f.write(text)
                return CostMap.load(path)

            crlf = load("crlf.map", "type octile\r\nheight 2\r\nwidth 3\r\nmap\r\n..@\r\n@..\r\n")
            self.assertEqual((crlf.width, crlf.height), (3, 2))
            self.assertEqual(crlf.obstacle, (False, False, True, True, False, False))
            for name, text, needle in [
                ("under.map", "height 1_0\nwidth 3\nmap\n", "1 to 65536"),
                ("huge.map", "height 70000\nwidth 3\nmap\n", "1 to 65536"),
                ("short.map", "height 2\nwidth 3\nmap\n...\n", "rows"),
                ("wide.map", "height 1\nwidth 3\nmap\n....\n", "width 3"),
                ("char.map", "height 1\nwidth 3\nmap\n.x.\n", "terrain"),
                ("grid.txt", "height 1\nwidth 3\nmap\n...\n", "Moving AI"),
                ("ros.yaml", "image: ros.pgm\n", "--export"),
            ]:
                with self.assertRaises(MapError) as e:
                    load(name, text)
                self.assertIn(needle, str(e.exception), name)
                self.assertIn(name, str(e.exception))


class AgainstRust(unittest.TestCase):
    def test_edge_count_equals_the_rust_lattice(self):
        exe = orchestrator()
        for downsample in (1, 2):
            out = subprocess.run([exe, "map", "--map", "campus", "--downsample", str(downsample)], check=True, capture_output=True, text=True).stdout
            edges = int(next(line.split()[1] for line in out.splitlines() if line.startswith("edges")))
            self.assertEqual(Lattice(CostMap.load("campus", downsample)).num_edges, edges)

    def test_exported_map_loads_as_the_same_cost_map(self):
        exe = orchestrator()
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "campus2.map")
            subprocess.run([exe, "map", "--map", "campus", "--downsample", "2", "--export", path], check=True, capture_output=True)
            self.assertEqual(CostMap.load(path, 1), CostMap.load("campus", 2))

    def test_shortest_path_costs_equal_the_rust_planner(self):
        exe = orchestrator()
        lat = Lattice(CostMap.load("campus"))
        ec = lat.costs([1.0] * lat.cells, [1.0] * 7)
        free = [v for v in range(lat.num_vertices) if lat.out[v]]
        rng = random.Random(5)
        compared = 0
        while compared < 12:
            a, b = rng.sample(free, 2)
            ca, ra, ha = lat.pose(a)
            cb, rb, hb = lat.pose(b)
            res = subprocess.run(
                [exe, "plan", "--json", "--from", f"{ca},{ra},{ha}", "--to", f"{cb},{rb},{hb}"],
                capture_output=True,
                text=True,
            )
            try:
                ours, path = ec.shortest_path(a, b)
            except PathError:
                self.assertNotEqual(res.returncode, 0, "Rust found a path that Python did not")
                continue
            self.assertEqual(res.returncode, 0, res.stderr)
            theirs = json.loads(res.stdout)
            self.assertTrue(math.isclose(ours, theirs["cost"], rel_tol=1e-12), (a, b, ours, theirs["cost"]))
            self.assertAlmostEqual(ec.cost(path), ours, delta=1e-9)
            self.assertAlmostEqual(ec.cost(theirs["vertices"]), theirs["cost"], delta=1e-9)
            compared += 1


if __name__ == "__main__":
    unittest.main()
