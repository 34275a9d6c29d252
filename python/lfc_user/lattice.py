"""The state lattice the vertex ids of the protocol refer to, for users who plan themselves.

The same geometry as the Rust planner (SPEC sections 2-3, ``planner/src/lattice.rs``): the
robot sits at the centre of its cell; the paper's seven primitives (straight; quarter circle
of radius 1; cubic Bezier turns to (2, 1) and (1, 2) with inner control points on the end
tangents at half the chord; right turns the mirror images), each a polyline of 64 segments,
clipped exactly at the cell borders; an edge exists when its start cell and every cell its
swept path passes through are free and on the map. Vertex ids are
``(row * W + col) * 4 + heading`` with headings 0 east, 1 north (toward row 0), 2 west,
3 south. Costs are ``sum_j w_j phi_j(e) + u_l t_l`` (paper eq. 1).

Maps: ``campus`` (the embedded map) and Moving AI ``.map`` files, downsampled as the planner
does (a cost cell is an obstacle when more than half of its pixels are not free). For a ROS
map_server map, write it as a Moving AI file first with
``orchestrator map --map FILE.yaml --downsample N --export FILE.map`` and use that with
downsample 1.
"""

from __future__ import annotations

import heapq
import math
from array import array
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

HEADINGS = 4
HEADING_STEP = ((1, 0), (0, -1), (-1, 0), (0, 1))
"""Unit step ``(dcol, drow)`` of each heading; north points toward row 0."""
SEGMENTS = 64
"""Segments of each primitive's polyline."""

_FREE = set(".GS")
_BLOCKED = set("@OTW")


class MapError(ValueError):
    """A map that cannot be read: the message names the file, the line and what was expected."""


@dataclass(frozen=True)
class CostMap:
    """``width x height`` cells, each free or an obstacle; cell ``j = row * width + col``."""

    width: int
    height: int
    obstacle: Tuple[bool, ...]

    @property
    def cells(self) -> int:
        """Number of cells."""
        return self.width * self.height

    def is_free(self, col: int, row: int) -> bool:
        """Whether ``(col, row)`` is on the map and free."""
        return 0 <= col < self.width and 0 <= row < self.height and not self.obstacle[row * self.width + col]

    @staticmethod
    def load(source: str, downsample: int = 1) -> "CostMap":
        """``campus`` or a Moving AI ``.map`` file, downsampled by ``downsample``."""
        if downsample < 1:
            raise MapError(f"--downsample {downsample}: expected a whole number of at least 1")
        if source == "campus":
            text = resources.files("lfc_user").joinpath("maps/campus.map").read_text(encoding="utf-8")
            width, height, pixels = parse_movingai(text, "<embedded campus>")
        else:
            path = Path(source)
            if path.suffix.lower() not in (".map", ".yaml", ".yml"):
                raise MapError(f"map `{source}`: expected `campus` or a Moving AI `.map` file")
            if path.suffix.lower() in (".yaml", ".yml"):
                raise MapError(
                    f"{source}: lfc_user reads `campus` and Moving AI .map files; write this ROS map "
                    f"as one with `orchestrator map --map {source} --downsample N --export FILE.map` "
                    "and pass that with --downsample 1"
                )
            try:
                text = path.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as e:
                raise MapError(f"{source}: cannot read the map: {e}") from None
            width, height, pixels = parse_movingai(text, source)
        return _downsample(width, height, pixels, downsample)


def parse_movingai(text: str, name: str) -> Tuple[int, int, List[bool]]:
    """Width, height and the not-free mask of a Moving AI map."""
    # Lines as Rust's str::lines gives them: split at \n, a trailing \r dropped.
    lines = [line[:-1] if line.endswith("\r") else line for line in text.split("\n")]
    if lines and lines[-1] == "":
        lines.pop()
    width = height = None
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        i += 1
        if not line:
            continue
        words = line.split()
        if words[0] == "type" and len(words) >= 2:
            continue
        if words[0] in ("height", "width") and len(words) >= 2:
            digits = words[1][1:] if words[1].startswith("+") else words[1]
            value = int(digits) if digits.isascii() and digits.isdigit() else 0
            if not 0 < value <= 1 << 16:
                raise MapError(f"{name}:{i}: `{line}`: expected a whole number from 1 to 65536")
            if words[0] == "height":
                height = value
            else:
                width = value
            continue
        if line == "map":
            break
        raise MapError(f"{name}:{i}: unexpected header line `{line}`: expected type, height, width or map")
    else:
        raise MapError(f"{name}: no `map` line: expected a header `height H`, `width W`, `map`")
    if width is None or height is None:
        raise MapError(f"{name}: the header needs `height` and `width` lines")
    pixels: List[bool] = []
    rows = 0
    for line in lines[i:]:
        i += 1
        row = line.rstrip()
        if rows == height:
            if row.strip():
                raise MapError(f"{name}:{i}: more rows than the header's height {height}")
            continue
        if len(row) != width:
            raise MapError(f"{name}:{i}: row {rows} has {len(row)} characters, expected width {width}")
        for col, c in enumerate(row):
            if c in _FREE:
                pixels.append(False)
            elif c in _BLOCKED:
                pixels.append(True)
            else:
                raise MapError(
                    f"{name}:{i}: unknown terrain character {c!r} in column {col}: expected one of . G S @ O T W"
                )
        rows += 1
    if rows < height:
        raise MapError(f"{name}: {rows} rows, expected the header's height {height}")
    return width, height, pixels


def _downsample(width: int, height: int, blocked_px: Sequence[bool], factor: int) -> CostMap:
    w, h = -(-width // factor), -(-height // factor)
    blocked = [0] * (w * h)
    total = [0] * (w * h)
    for row in range(height):
        base = (row // factor) * w
        for col in range(width):
            j = base + col // factor
            total[j] += 1
            if blocked_px[row * width + col]:
                blocked[j] += 1
    return CostMap(w, h, tuple(2 * b > t for b, t in zip(blocked, total)))


@dataclass(frozen=True)
class Primitive:
    """A motion primitive in the robot's frame (x forward, y left): end offset ``(forward,
    left)``, heading change in quarter turns (counter-clockwise positive), swept polyline."""

    name: str
    left: int
    forward: int
    quarter_turns: int
    polyline: Tuple[Tuple[float, float], ...]

    @property
    def length(self) -> float:
        """Length of the swept polyline, in cells (= travel time ``t_l`` at 1 cell/s)."""
        pts = self.polyline
        total = 0.0
        for a, b in zip(pts, pts[1:]):  # left to right, as Rust sums (Python >= 3.12's sum()
            total += math.hypot(b[0] - a[0], b[1] - a[1])  # compensates, which differs)
        return total


def paper_primitives() -> List[Primitive]:
    """The paper's set in feature order: S(0,1), L(1,1), L(2,1), L(1,2), R(-1,1), R(-2,1), R(-1,2)."""
    quarter = [
        (math.sin(a), 1.0 - math.cos(a))
        for a in (math.pi / 2 * k / SEGMENTS for k in range(SEGMENTS + 1))
    ]
    lefts = [
        _snap(Primitive("L(1,1)", 1, 1, 1, tuple(quarter))),
        _snap(_bezier("L(2,1)", 2, 1)),
        _snap(_bezier("L(1,2)", 1, 2)),
    ]
    rights = [
        Primitive(
            q.name.replace("L(", "R(-", 1),
            -q.left,
            q.forward,
            -q.quarter_turns,
            tuple((x, -y) for x, y in q.polyline),
        )
        for q in lefts
    ]
    return [Primitive("S(0,1)", 0, 1, 0, ((0.0, 0.0), (1.0, 0.0)))] + lefts + rights


def _bezier(name: str, left: int, forward: int) -> Primitive:
    p3 = (float(forward), float(left))
    h = 0.5 * math.hypot(p3[0], p3[1])
    p1 = (h, 0.0)
    p2 = (p3[0], p3[1] - h)
    pts = []
    for k in range(SEGMENTS + 1):
        t = k / SEGMENTS
        s = 1.0 - t
        b0, b1, b2, b3 = s * s * s, 3.0 * s * s * t, 3.0 * s * t * t, t * t * t
        pts.append((b0 * 0.0 + b1 * p1[0] + b2 * p2[0] + b3 * p3[0], b0 * 0.0 + b1 * p1[1] + b2 * p2[1] + b3 * p3[1]))
    return Primitive(name, left, forward, 1, tuple(pts))


def _snap(prim: Primitive) -> Primitive:
    pts = list(prim.polyline)
    pts[0] = (0.0, 0.0)
    pts[-1] = (float(prim.forward), float(prim.left))
    return Primitive(prim.name, prim.left, prim.forward, prim.quarter_turns, tuple(pts))


def clip_segment(a: Tuple[float, float], b: Tuple[float, float]) -> List[Tuple[int, int, float]]:
    """The length of segment ``a -> b`` inside each unit cell it crosses, ``(col, row, length)``."""
    d = (b[0] - a[0], b[1] - a[1])
    length = math.hypot(d[0], d[1])
    ts = [0.0, 1.0]
    for pos, dp in ((a[0], d[0]), (a[1], d[1])):
        if dp != 0.0:
            lo, hi = (pos, pos + dp) if dp > 0.0 else (pos + dp, pos)
            k = math.floor(lo) + 1.0
            while k < hi:
                t = (k - pos) / dp
                if 0.0 < t < 1.0:
                    ts.append(t)
                k += 1.0
    ts.sort()
    out = []
    for t0, t1 in zip(ts, ts[1:]):
        if t1 - t0 <= 0.0:
            continue
        mid = 0.5 * (t0 + t1)
        out.append((math.floor(a[0] + mid * d[0]), math.floor(a[1] + mid * d[1]), (t1 - t0) * length))
    return out


@dataclass(frozen=True)
class Footprint:
    """Where primitive ``l`` at one heading runs, relative to its start cell: ``cells`` are
    ``(dcol, drow, length)``; the end is ``end`` cells away, facing ``end_heading``."""

    cells: Tuple[Tuple[int, int, float], ...]
    end: Tuple[int, int]
    end_heading: int


def footprint(prim: Primitive, heading: int) -> Footprint:
    """The footprint of ``prim`` applied at ``heading`` from the centre of cell (0, 0)."""
    fwd = HEADING_STEP[heading]
    lft = HEADING_STEP[(heading + 1) % HEADINGS]
    pts = [(0.5 + x * fwd[0] + y * lft[0], 0.5 + x * fwd[1] + y * lft[1]) for x, y in prim.polyline]
    acc: Dict[Tuple[int, int], float] = {}
    order: List[Tuple[int, int]] = []
    for a, b in zip(pts, pts[1:]):
        for c, r, length in clip_segment(a, b):
            if (c, r) not in acc:
                acc[(c, r)] = 0.0
                order.append((c, r))
            acc[(c, r)] += length
    cells = sorted(((c, r, acc[(c, r)]) for c, r in order if acc[(c, r)] > 1e-12), key=lambda e: (e[1], e[0]))
    end = (prim.forward * fwd[0] + prim.left * lft[0], prim.forward * fwd[1] + prim.left * lft[1])
    return Footprint(tuple(cells), end, (heading + prim.quarter_turns) % HEADINGS)


class PathError(ValueError):
    """A vertex sequence that is not a lattice path; the message says where."""


class Lattice:
    """The state lattice of a cost map under the paper's primitives."""

    def __init__(self, cost_map: CostMap) -> None:
        self.map = cost_map
        self.width, self.height = cost_map.width, cost_map.height
        self.primitives = paper_primitives()
        self.times = [prim.length for prim in self.primitives]
        m = len(self.primitives)
        self.footprints = [footprint(prim, hd) for hd in range(HEADINGS) for prim in self.primitives]
        w = self.width
        # Per footprint: (cell delta, length) pairs and the vertex-id delta of its end.
        self._deltas = [tuple((dr * w + dc, length) for dc, dr, length in f.cells) for f in self.footprints]
        # out[v] = list of (target, primitive)
        self.out: List[List[Tuple[int, int]]] = [[] for _ in range(self.num_vertices)]
        for row in range(self.height):
            for col in range(w):
                if not cost_map.is_free(col, row):
                    continue
                cell = row * w + col
                for hd in range(HEADINGS):
                    edges = self.out[cell * HEADINGS + hd]
                    for l in range(m):
                        f = self.footprints[hd * m + l]
                        if all(cost_map.is_free(col + dc, row + dr) for dc, dr, _ in f.cells):
                            end_cell = (row + f.end[1]) * w + col + f.end[0]
                            edges.append((end_cell * HEADINGS + f.end_heading, l))

    @property
    def cells(self) -> int:
        """Number of cost cells (the length of ``w``)."""
        return self.width * self.height

    @property
    def num_vertices(self) -> int:
        """``W x H x 4``."""
        return self.width * self.height * HEADINGS

    @property
    def num_edges(self) -> int:
        """Number of edges."""
        return sum(len(e) for e in self.out)

    def vertex(self, col: int, row: int, heading: int) -> int:
        """The id of a pose."""
        return (row * self.width + col) * HEADINGS + heading

    def pose(self, v: int) -> Tuple[int, int, int]:
        """``(col, row, heading)`` of a vertex id."""
        cell = v // HEADINGS
        return cell % self.width, cell // self.width, v % HEADINGS

    def edge_between(self, a: int, b: int) -> Optional[int]:
        """The primitive of the edge ``a -> b`` (the first in set order), or None."""
        for target, l in self.out[a]:
            if target == b:
                return l
        return None

    def edge_cells(self, v: int, l: int) -> Iterable[Tuple[int, float]]:
        """``phi(e)`` of primitive ``l`` applied at ``v``: ``(cell, length)`` pairs."""
        cell = v // HEADINGS
        return ((cell + d, length) for d, length in self._deltas[(v % HEADINGS) * len(self.primitives) + l])

    def edge_cost(self, v: int, l: int, w: Sequence[float], u: Sequence[float]) -> float:
        """``c(e) = sum_j w_j phi_j(e) + u_l t_l`` (paper eq. 1)."""
        cell = v // HEADINGS
        c = u[l] * self.times[l]
        for d, length in self._deltas[(v % HEADINGS) * len(self.primitives) + l]:
            c += w[cell + d] * length
        return c

    def primitives_of(self, path: Sequence[int]) -> List[int]:
        """The primitive of each edge of ``path``; :class:`PathError` when it is not a lattice path."""
        n = self.num_vertices
        if len(path) == 0:
            raise PathError("the path is empty: expected at least the start vertex")
        for i, v in enumerate(path):
            if not 0 <= v < n:
                raise PathError(f"vertex {v} at position {i} is out of range: the lattice has {n} vertices")
        out = []
        for i in range(len(path) - 1):
            l = self.edge_between(path[i], path[i + 1])
            if l is None:
                raise PathError(f"no lattice edge joins vertex {path[i]} to vertex {path[i + 1]} (positions {i} and {i + 1})")
            out.append(l)
        return out

    def path_cost(self, path: Sequence[int], w: Sequence[float], u: Sequence[float]) -> float:
        """``C(P, w, u)``: the sum of the edge costs (paper eq. 2)."""
        total = 0.0
        for v, l in zip(path, self.primitives_of(path)):
            total += self.edge_cost(v, l, w, u)
        return total

    def costs(self, w: Sequence[float], u: Sequence[float]) -> "EdgeCosts":
        """Every edge's cost under ``w``, ``u``, computed once, for many searches."""
        return EdgeCosts(self, w, u)


class EdgeCosts:
    """The edge costs of a lattice under one weight vector, and shortest paths under them."""

    def __init__(self, lattice: Lattice, w: Sequence[float], u: Sequence[float]) -> None:
        if len(w) != lattice.cells or len(u) != len(lattice.primitives):
            raise ValueError(
                f"{len(w)} cell and {len(u)} motion weights: expected {lattice.cells} and {len(lattice.primitives)}"
            )
        self.lattice = lattice
        self.w, self.u = list(w), list(u)
        self.out = [[(t, lattice.edge_cost(v, l, self.w, self.u)) for t, l in edges] for v, edges in enumerate(lattice.out)]
        # A* heuristic: Euclidean distance between cell centres times (min w + min u), a lower
        # bound of every edge's cost per cell of displacement.
        self._scale = min(self.w) + min(self.u)

    def cost(self, path: Sequence[int]) -> float:
        """``C(P)`` under these weights."""
        return self.lattice.path_cost(path, self.w, self.u)

    def shortest_path(self, start: int, goal: int) -> Tuple[float, List[int]]:
        """The cheapest path from ``start`` to ``goal`` (A*), and its cost; :class:`PathError`
        when the goal cannot be reached."""
        lat = self.lattice
        width = lat.width
        gc, gr = (goal // HEADINGS) % width, (goal // HEADINGS) // width
        scale = self._scale

        def h(v: int) -> float:
            cell = v // HEADINGS
            return scale * math.hypot(cell % width - gc, cell // width - gr)

        best = {start: 0.0}
        parent = {start: -1}
        heap = [(h(start), 0.0, start)]
        done = set()
        out = self.out
        while heap:
            _, g, v = heapq.heappop(heap)
            if v in done:
                continue
            if v == goal:
                path = [v]
                while parent[path[-1]] != -1:
                    path.append(parent[path[-1]])
                path.reverse()
                return g, path
            done.add(v)
            for t, c in out[v]:
                ng = g + c
                if ng < best.get(t, math.inf):
                    best[t] = ng
                    parent[t] = v
                    heapq.heappush(heap, (ng + h(t), ng, t))
        raise PathError(f"no path from vertex {start} to vertex {goal}")
