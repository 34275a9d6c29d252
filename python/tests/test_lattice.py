"""The Python lattice loads the lattice file the Rust planner writes, and rejects bad ones.

The file comes from the real ``orchestrator`` binary (``$LFC_ORCHESTRATOR``, else
``target/release/orchestrator`` of the checkout); without it these tests skip, except under
``CI=true``, where a missing binary fails. The path-for-path comparison with the Rust planner
is ``tests/tests/lattice_file.rs``.
"""

import json
import math
import os
import subprocess
import tempfile
import unittest
from pathlib import Path

from lfc_user.lattice import HEADINGS, Lattice, LatticeFileError, PathError

ROOT = Path(__file__).resolve().parents[2]


def orchestrator():
    path = Path(os.environ.get("LFC_ORCHESTRATOR", ROOT / "target" / "release" / "orchestrator"))
    if path.exists():
        return str(path)
    if os.environ.get("CI") == "true":
        raise AssertionError(f"{path} is missing (CI=true): build it with `cargo build --release --workspace --bins`")
    raise unittest.SkipTest(f"{path} is missing: build it to compare with the Rust planner")


def export(d, downsample=1):
    """Write campus's lattice file into folder ``d``; its path and the map command's output."""
    path = os.path.join(d, f"campus{downsample}.json")
    out = subprocess.run(
        [orchestrator(), "map", "--map", "campus", "--downsample", str(downsample), "--export-lattice", path],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return path, out


class FromTheRustFile(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.TemporaryDirectory()
        cls.path, cls.map_out = export(cls.dir.name)
        cls.lat = Lattice.load(cls.path)

    @classmethod
    def tearDownClass(cls):
        cls.dir.cleanup()

    def test_edge_count_equals_the_rust_lattice(self):
        edges = int(next(line.split()[1] for line in self.map_out.splitlines() if line.startswith("edges")))
        self.assertEqual(self.lat.num_edges, edges)
        self.assertEqual((self.lat.width, self.lat.height), (64, 43))
        with tempfile.TemporaryDirectory() as d:
            path, out = export(d, 2)
            edges = int(next(line.split()[1] for line in out.splitlines() if line.startswith("edges")))
            self.assertEqual(Lattice.load(path).num_edges, edges)

    def test_footprint_lengths_sum_to_the_primitive_length(self):
        for prim in self.lat.primitives:
            self.assertEqual(prim.travel_time, prim.length)
            for heading in range(HEADINGS):
                f = self.lat.footprint(heading, prim.index)
                self.assertAlmostEqual(sum(c[2] for c in f.cells), prim.length, delta=1e-9)
        self.assertEqual([p.name for p in self.lat.primitives], ["S(0,1)", "L(1,1)", "L(2,1)", "L(1,2)", "R(-1,1)", "R(-2,1)", "R(-1,2)"])
        self.assertEqual([p.class_ for p in self.lat.primitives], ["straight"] + ["left"] * 3 + ["right"] * 3)

    def test_path_cost_and_errors(self):
        lat = self.lat
        ec = lat.costs([1.0] * lat.cells, [1.0] * 7)
        start = next(v for v in range(lat.num_vertices) if lat.out[v])
        target, l = lat.out[start][0]
        self.assertAlmostEqual(ec.cost([start, target]), 2 * lat.times[l], delta=1e-12)
        with self.assertRaises(PathError):
            lat.path_cost([start, start], ec.w, ec.u)
        with self.assertRaises(PathError):
            lat.path_cost([lat.num_vertices], ec.w, ec.u)
        self.assertEqual(ec.shortest_path(start, start), (0.0, [start]))
        blocked = next(v for v in range(lat.num_vertices) if not lat.out[v])
        with self.assertRaises(PathError):
            ec.shortest_path(start, blocked)
        cost, path = ec.shortest_path(start, target)
        self.assertTrue(math.isclose(cost, ec.cost(path), rel_tol=1e-12))

    def test_bad_files_raise_an_error_naming_the_file(self):
        text = Path(self.path).read_text(encoding="utf-8")
        good = json.loads(text)
        with tempfile.TemporaryDirectory() as d:
            def broken(name, change):
                data = json.loads(text)
                change(data)
                return name, json.dumps(data)

            cases = [
                ("truncated.json", text[: len(text) // 2], "not JSON"),
                (*broken("version.json", lambda d: d.update(version=2)), "version"),
                (*broken("format.json", lambda d: d.update(format="x")), "format"),
                (*broken("rows.json", lambda d: d["map"]["rows"].pop()), "map.rows"),
                (*broken("char.json", lambda d: d["map"]["rows"].__setitem__(0, "x" * 64)), "character"),
                (*broken("feet.json", lambda d: d["footprints"].pop()), "footprints"),
                (*broken("phi.json", lambda d: d["footprints"][3]["cells"][0].__setitem__(2, -1.0)), "phi"),
                (*broken("class.json", lambda d: d["primitives"][0].update({"class": "up"})), "class"),
                (*broken("missing.json", lambda d: d.pop("primitives")), "primitives"),
            ]
            for name, content, needle in cases:
                path = os.path.join(d, name)
                Path(path).write_text(content, encoding="utf-8")
                with self.assertRaises(LatticeFileError) as e:
                    Lattice.load(path)
                self.assertIn(needle, str(e.exception), name)
                self.assertIn(name, str(e.exception))
            with self.assertRaises(LatticeFileError) as e:
                Lattice.load(os.path.join(d, "absent.json"))
            self.assertIn("absent.json: cannot read", str(e.exception))
        self.assertEqual(Lattice(good, "x").num_edges, self.lat.num_edges)


if __name__ == "__main__":
    unittest.main()
