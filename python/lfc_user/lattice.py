"""The state lattice the vertex ids of the protocol refer to, loaded from a lattice file.

The orchestrator gives every user command ``--lattice PATH``, a lattice file (JSON, written by
the Rust planner's ``planner::lattice_file``; ``orchestrator map --map M --downsample N
--export-lattice FILE`` writes one by hand; every field is described in
``docs/USER_PROTOCOL.md``, section "The lattice file"). It holds the cost cells after
downsampling, the headings, the primitives and, per (start heading, primitive), the footprint:
the cells its swept path crosses, relative to the start cell, with their exact lengths ``phi``.
Version 1 is the paper's set (4 headings, one motion class per primitive); version 2 a set from
a Nav2 or SBPL primitive file (``N`` headings, motion classes, per footprint its class
``primitive`` and its ``travel_time``). There is no geometry here: this module only applies the
file's rules, as the planner does:

* vertex id ``(row * W + col) * N + heading`` (version 1: ``N`` = 4 headings, 0 east, 1 north
  toward row 0, 2 west, 3 south); cell ``j = row * W + col``;
* the footprints of heading ``h`` are its motions ``k = 0, 1, ...`` in file order (version 1:
  ``k`` is the primitive ``l``); an edge applies motion ``k`` at a vertex whose cell is free; it
  exists when every cell of its footprint, placed at the start cell, is on the map and free
  (a turn in place has no cells); out-edges in motion order;
* ``c(e) = u_l t + sum_j w_j phi_j(e)``, ``l`` the motion's class and ``t`` its travel time,
  summed in that order, the cells in footprint order (paper eq. 1); ``C(P) = sum of c(e)``
  along the path (eq. 5);
* A* as in ``planner/src/search.rs``: heuristic ``(min w + min u * r) * sqrt(dx*dx + dy*dy)``
  between cell centres (``r`` = the file's ``time_per_length``, 1 for a version-1 file without it), open list ordered by lowest ``f``, then highest ``g``, then lowest
  vertex id; a vertex's predecessor is replaced only by a strictly cheaper one; the goal is a
  vertex (its heading must match).

With the same weights, :meth:`EdgeCosts.shortest_path` returns the Rust planner's path vertex
for vertex and its cost bit for bit (``tests/tests/lattice_file.rs`` checks it).
"""

from __future__ import annotations

import heapq
import json
import math
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple

FORMAT = "lfc-lattice"
"""The ``format`` field of a lattice file."""
VERSION = 1
"""The lattice-file version of the paper's set."""
VERSION_CLASSES = 2
"""The lattice-file version of a primitive file's set (``N`` headings, motion classes)."""
HEADINGS = 4
"""Headings of a version-1 lattice (the paper's set)."""
KINDS = ("straight", "left", "right", "in_place", "reverse")
"""The ``class`` of a motion class."""


class LatticeFileError(ValueError):
    """A lattice file that cannot be read: the message names the file and what was expected."""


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


@dataclass(frozen=True)
class Primitive:
    """A motion primitive (version 2: a motion class) as the file describes it
    (``primitives[l]``): its name and ``class_`` (``straight``, ``left``, ``right``; version 2
    also ``in_place``, ``reverse``); in version 1 also its end offset ``left`` cells to the left
    and ``forward`` cells ahead, its heading change in quarter turns (counter-clockwise
    positive), its length and travel time ``t_l``, and its swept polyline in the robot's frame
    (x forward, y left). Version 2 leaves those ``None``: a class's motions differ per heading
    (see :class:`Footprint`)."""

    index: int
    name: str
    class_: str
    left: Optional[int]
    forward: Optional[int]
    quarter_turns: Optional[int]
    length: Optional[float]
    travel_time: Optional[float]
    polyline: Optional[Tuple[Tuple[float, float], ...]]


@dataclass(frozen=True)
class Footprint:
    """Where a motion of class ``primitive`` at ``start_heading`` runs, relative to its start
    cell: ``cells`` are ``(dcol, drow, phi)`` in file order (none for a turn in place); the end
    is ``end = (dcol, drow)`` cells away, facing ``end_heading``; it takes ``travel_time``."""

    start_heading: int
    primitive: int
    cells: Tuple[Tuple[int, int, float], ...]
    end: Tuple[int, int]
    end_heading: int
    travel_time: float


class PathError(ValueError):
    """A vertex sequence that is not a lattice path, or a task without one; the message says where."""


class _Reader:
    """Typed access to the parsed JSON, with errors naming the file and the field."""

    def __init__(self, name: str) -> None:
        self.name = name

    def fail(self, message: str) -> LatticeFileError:
        return LatticeFileError(f"{self.name}: {message}")

    def obj(self, value: Any, what: str) -> Dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(f"{what}: expected a JSON object")
        return value

    def field(self, obj: Dict[str, Any], key: str, what: str) -> Any:
        if key not in obj:
            raise self.fail(f"{what}: missing field `{key}`")
        return obj[key]

    def int_(self, value: Any, what: str, lo: int = 0) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < lo:
            raise self.fail(f"{what} = {value!r}: expected a whole number >= {lo}")
        return value

    def any_int(self, value: Any, what: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(f"{what} = {value!r}: expected a whole number")
        return value

    def num(self, value: Any, what: str, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(f"{what} = {value!r}: expected a finite number")
        if positive and not value > 0:
            raise self.fail(f"{what} = {value!r}: expected a number > 0")
        return float(value)

    def list_(self, value: Any, what: str) -> List[Any]:
        if not isinstance(value, list):
            raise self.fail(f"{what}: expected a JSON array")
        return value

    def str_(self, value: Any, what: str) -> str:
        if not isinstance(value, str):
            raise self.fail(f"{what}: expected a string")
        return value


class Lattice:
    """The state lattice of a lattice file: cost map, primitives, footprints and edges."""

    def __init__(self, data: Any, name: str = "<lattice>") -> None:
        """Build the lattice from a parsed lattice file (``json.load``); ``name`` names it in
        errors. :meth:`load` reads one from a path."""
        rd = _Reader(name)
        top = rd.obj(data, "the file")
        fmt = top.get("format")
        if fmt != FORMAT:
            raise rd.fail(f"format {fmt!r}: expected {FORMAT!r} (a file written by `orchestrator map --export-lattice`)")
        version = top.get("version")
        if version not in (VERSION, VERSION_CLASSES) or isinstance(version, bool):
            raise rd.fail(f"version {version!r}: this lfc_user reads lattice files of version {VERSION} and {VERSION_CLASSES}")
        classes = version == VERSION_CLASSES
        self.version: int = version
        m = rd.obj(rd.field(top, "map", "the file"), "map")
        self.width = rd.int_(rd.field(m, "width", "map"), "map.width", 1)
        self.height = rd.int_(rd.field(m, "height", "map"), "map.height", 1)
        rows = rd.list_(rd.field(m, "rows", "map"), "map.rows")
        if len(rows) != self.height:
            raise rd.fail(f"map.rows has {len(rows)} rows, expected map.height = {self.height}")
        obstacle: List[bool] = []
        for r, row in enumerate(rows):
            row = rd.str_(row, f"map.rows[{r}]")
            if len(row) != self.width:
                raise rd.fail(f"map.rows[{r}] has {len(row)} characters, expected map.width = {self.width}")
            bad = set(row) - {".", "@"}
            if bad:
                raise rd.fail(f"map.rows[{r}] has the character {sorted(bad)[0]!r}: expected '.' (free) or '@' (obstacle)")
            obstacle.extend(c == "@" for c in row)
        self.map = CostMap(self.width, self.height, tuple(obstacle))
        hd = rd.obj(rd.field(top, "headings", "the file"), "headings")
        count = rd.field(hd, "count", "headings")
        if classes:
            count = rd.int_(count, "headings.count", 1)
        elif count != HEADINGS or isinstance(count, bool):
            raise rd.fail(f"headings.count = {count!r}: expected {HEADINGS}")
        self.headings: int = count
        """Number of headings ``N``."""
        self.time_per_length = 1.0
        """The heuristic's factor on ``min u``: the file's ``time_per_length`` (required in version 2; a
        version-1 file without it: 1)."""
        if classes or "time_per_length" in top:
            self.time_per_length = rd.num(rd.field(top, "time_per_length", "the file"), "time_per_length", True)

        prims = rd.list_(rd.field(top, "primitives", "the file"), "primitives")
        if not prims:
            raise rd.fail("primitives: expected at least one")
        self.primitives: List[Primitive] = []
        for i, p in enumerate(prims):
            what = f"primitives[{i}]"
            p = rd.obj(p, what)
            if rd.int_(rd.field(p, "index", what), f"{what}.index") != i:
                raise rd.fail(f"{what}.index = {p['index']}: expected {i}")
            class_ = rd.str_(rd.field(p, "class", what), f"{what}.class")
            if classes:
                if class_ not in KINDS:
                    raise rd.fail(f"{what}.class = {class_!r}: expected one of {', '.join(KINDS)}")
                self.primitives.append(
                    Primitive(i, rd.str_(rd.field(p, "name", what), f"{what}.name"), class_, None, None, None, None, None, None)
                )
                continue
            poly = [rd.list_(pt, f"{what}.polyline") for pt in rd.list_(rd.field(p, "polyline", what), f"{what}.polyline")]
            if len(poly) < 2 or any(len(pt) != 2 for pt in poly):
                raise rd.fail(f"{what}.polyline: expected at least 2 points [x, y]")
            if class_ not in ("straight", "left", "right"):
                raise rd.fail(f"{what}.class = {class_!r}: expected 'straight', 'left' or 'right'")
            self.primitives.append(
                Primitive(
                    index=i,
                    name=rd.str_(rd.field(p, "name", what), f"{what}.name"),
                    class_=class_,
                    left=rd.any_int(rd.field(p, "left", what), f"{what}.left"),
                    forward=rd.any_int(rd.field(p, "forward", what), f"{what}.forward"),
                    quarter_turns=rd.any_int(rd.field(p, "quarter_turns", what), f"{what}.quarter_turns"),
                    length=rd.num(rd.field(p, "length", what), f"{what}.length", True),
                    travel_time=rd.num(rd.field(p, "travel_time", what), f"{what}.travel_time", True),
                    polyline=tuple((rd.num(x, f"{what}.polyline"), rd.num(y, f"{what}.polyline")) for x, y in poly),
                )
            )
        self.times: List[float] = [p.travel_time or 0.0 for p in self.primitives]
        """Version 1: travel times ``t_l``, in motion-weight order (version 2: per footprint,
        :attr:`Footprint.travel_time`)."""
        nprim = len(self.primitives)
        nhead = self.headings
        feet = rd.list_(rd.field(top, "footprints", "the file"), "footprints")
        if not classes and len(feet) != HEADINGS * nprim:
            raise rd.fail(f"{len(feet)} footprints: expected one per heading and primitive, {HEADINGS} x {nprim} = {HEADINGS * nprim}")
        self.footprints: List[Footprint] = []
        """Heading-major: the motions of heading ``h`` are ``footprints[first[h]:first[h + 1]]``."""
        self.first: List[int] = [0] * (nhead + 1)
        """Where each heading's footprints start in :attr:`footprints`."""
        for k, f in enumerate(feet):
            what = f"footprints[{k}]"
            f = rd.obj(f, what)
            start_heading = rd.int_(rd.field(f, "start_heading", what), f"{what}.start_heading")
            prim = rd.int_(rd.field(f, "primitive", what), f"{what}.primitive")
            if classes:
                if start_heading >= nhead or (self.footprints and start_heading < self.footprints[-1].start_heading):
                    raise rd.fail(f"{what} starts at heading {start_heading}: expected headings in ascending order, 0 to {nhead - 1}")
                if prim >= nprim:
                    raise rd.fail(f"{what}.primitive = {prim}: expected a class 0 to {nprim - 1}")
                travel_time = rd.num(rd.field(f, "travel_time", what), f"{what}.travel_time", True)
            elif (start_heading, prim) != (k // nprim, k % nprim):
                raise rd.fail(
                    f"{what} is for heading {start_heading} and primitive {prim}: expected heading {k // nprim} and primitive {k % nprim} (heading-major order)"
                )
            else:
                travel_time = self.times[prim]
            self.first[start_heading + 1] = k + 1
            end = rd.list_(rd.field(f, "end", what), f"{what}.end")
            if len(end) != 2:
                raise rd.fail(f"{what}.end: expected [dcol, drow]")
            end_heading = rd.int_(rd.field(f, "end_heading", what), f"{what}.end_heading")
            if end_heading >= nhead:
                raise rd.fail(f"{what}.end_heading = {end_heading}: expected 0 to {nhead - 1}")
            cells = []
            for c in rd.list_(rd.field(f, "cells", what), f"{what}.cells"):
                c = rd.list_(c, f"{what}.cells")
                if len(c) != 3:
                    raise rd.fail(f"{what}.cells: expected [dcol, drow, phi] triples")
                cells.append((rd.any_int(c[0], f"{what}.cells"), rd.any_int(c[1], f"{what}.cells"), rd.num(c[2], f"{what}.cells phi", True)))
            end_off = (rd.any_int(end[0], f"{what}.end"), rd.any_int(end[1], f"{what}.end"))
            if not cells and end_off != (0, 0):
                raise rd.fail(f"{what} has no cells")
            if end_off != (0, 0) and end_off not in {(c, r) for c, r, _ in cells}:
                raise rd.fail(f"{what}.end = {list(end_off)} is not among its cells")
            self.footprints.append(Footprint(start_heading, prim, tuple(cells), end_off, end_heading, travel_time))
        for h in range(nhead):
            # headings without footprints start where the previous one ended
            self.first[h + 1] = max(self.first[h + 1], self.first[h])
        if self.first[nhead] != len(self.footprints):
            raise rd.fail("footprints: expected them grouped by start heading")
        self._class = [f.primitive for f in self.footprints]
        self._time = [f.travel_time for f in self.footprints]

        w = self.width
        # Per footprint: (cell delta, phi) pairs in file order, as the planner keeps them.
        self._deltas = [tuple((dr * w + dc, phi) for dc, dr, phi in f.cells) for f in self.footprints]
        self.out: List[List[Tuple[int, int]]] = [[] for _ in range(self.num_vertices)]
        """``out[v]``: the out-edges of ``v`` as ``(target, motion k)``, in motion order."""
        # The edge rule, per footprint: the columns and rows where all its cells are on the
        # map, its cells as index deltas, and its end as a vertex-id delta.
        blocked = self.map.obstacle
        rules = []
        for f in self.footprints:
            cols = [dc for dc, _, _ in f.cells] or [0]
            rows_ = [dr for _, dr, _ in f.cells] or [0]
            rules.append(
                (
                    -min(cols),
                    w - max(cols),
                    -min(rows_),
                    self.height - max(rows_),
                    tuple(dr * w + dc for dc, dr, _ in f.cells),
                    (f.end[1] * w + f.end[0]) * nhead + f.end_heading,
                )
            )
        for row in range(self.height):
            for col in range(w):
                cell = row * w + col
                if blocked[cell]:
                    continue
                for h in range(nhead):
                    edges = self.out[cell * nhead + h]
                    first = self.first[h]
                    for k in range(self.first[h + 1] - first):
                        col_lo, col_hi, row_lo, row_hi, deltas, to = rules[first + k]
                        if not (col_lo <= col < col_hi and row_lo <= row < row_hi):
                            continue
                        for d in deltas:
                            if blocked[cell + d]:
                                break
                        else:
                            edges.append((cell * nhead + to, k))

    @staticmethod
    def load(path: str) -> "Lattice":
        """Read the lattice file at ``path`` (the ``--lattice`` argument of a user command);
        :class:`LatticeFileError` naming the file when it cannot be read or is not one."""
        try:
            with open(path, encoding="utf-8") as f:
                data = json.load(f)
        except OSError as e:
            raise LatticeFileError(f"{path}: cannot read: {e}") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise LatticeFileError(f"{path}: not JSON ({e}): expected a lattice file") from None
        return Lattice(data, path)

    @property
    def cells(self) -> int:
        """Number of cost cells (the length of ``w``)."""
        return self.width * self.height

    @property
    def num_vertices(self) -> int:
        """``W x H x N``."""
        return self.width * self.height * self.headings

    @property
    def num_edges(self) -> int:
        """Number of edges."""
        return sum(len(e) for e in self.out)

    def footprint(self, heading: int, k: int) -> Footprint:
        """The footprint of motion ``k`` (version 1: primitive ``k``) applied at ``heading``."""
        return self.footprints[self.first[heading] + k]

    def class_of(self, v: int, k: int) -> int:
        """The motion class ``l`` (the index into ``u``) of motion ``k`` at vertex ``v``."""
        return self._class[self.first[v % self.headings] + k]

    def vertex(self, col: int, row: int, heading: int) -> int:
        """The id of a pose."""
        return (row * self.width + col) * self.headings + heading

    def pose(self, v: int) -> Tuple[int, int, int]:
        """``(col, row, heading)`` of a vertex id."""
        cell = v // self.headings
        return cell % self.width, cell // self.width, v % self.headings

    def edge_between(self, a: int, b: int) -> Optional[int]:
        """The motion ``k`` of the edge ``a -> b`` (the first in set order), or None."""
        for target, l in self.out[a]:
            if target == b:
                return l
        return None

    def edge_cells(self, v: int, k: int) -> Iterable[Tuple[int, float]]:
        """``phi(e)`` of motion ``k`` applied at ``v``: ``(cell, length)`` pairs."""
        cell = v // self.headings
        return ((cell + d, length) for d, length in self._deltas[self.first[v % self.headings] + k])

    def edge_cost(self, v: int, k: int, w: Sequence[float], u: Sequence[float]) -> float:
        """``c(e) = u_l t + sum_j w_j phi_j(e)`` (paper eq. 1) of motion ``k`` at ``v``, ``l``
        its class and ``t`` its travel time, in the planner's order."""
        cell = v // self.headings
        i = self.first[v % self.headings] + k
        c = u[self._class[i]] * self._time[i]
        for d, length in self._deltas[i]:
            c += w[cell + d] * length
        return c

    def primitives_of(self, path: Sequence[int]) -> List[int]:
        """The motion ``k`` of each edge of ``path`` (version 1: its primitive; :meth:`class_of`
        gives the class); :class:`PathError` when it is not a lattice path."""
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
        """``C(P, w, u)``: the sum of the edge costs along the path (paper eq. 5)."""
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
        self.w, self.u = [float(x) for x in w], [float(x) for x in u]
        if any(not (math.isfinite(x) and x >= 0.0) for x in self.w + self.u):
            raise ValueError("weights must be finite numbers >= 0")
        self.out = [[(t, lattice.edge_cost(v, l, self.w, self.u)) for t, l in edges] for v, edges in enumerate(lattice.out)]
        # The planner's heuristic factor: min w + min u * r (each at least 0).
        self._scale = max(min(self.w), 0.0) + max(min(self.u), 0.0) * lattice.time_per_length

    def cost(self, path: Sequence[int]) -> float:
        """``C(P)`` under these weights."""
        return self.lattice.path_cost(path, self.w, self.u)

    def shortest_path(self, start: int, goal: int) -> Tuple[float, List[int]]:
        """The cheapest path from ``start`` to ``goal`` (A*, as the Rust planner searches) and
        its cost; :class:`PathError` when a vertex is out of range, blocked, or the goal cannot
        be reached."""
        lat = self.lattice
        n = lat.num_vertices
        for what, v in (("start", start), ("goal", goal)):
            if not 0 <= v < n:
                raise PathError(f"{what} vertex {v} is out of range: the lattice has {n} vertices")
        for what, v in (("start", start), ("goal", goal)):
            if not lat.out[v] and not (what == "goal" and v == start):
                raise PathError(f"{what} vertex {v} lies in an obstacle or has no lattice edges")
        width = lat.width
        nhead = lat.headings
        gcell = goal // nhead
        gx, gy = float(gcell % width), float(gcell // width)
        scale = self._scale
        sqrt = math.sqrt

        def h(v: int) -> float:
            c = v // nhead
            dx, dy = float(c % width) - gx, float(c // width) - gy
            return scale * sqrt(dx * dx + dy * dy)

        # Entries (f, -g, v): the lowest f first, then the highest g, then the lowest id, as
        # the planner's open list orders them. An entry whose g is no longer the vertex's best
        # is stale (the planner lowers the key in place instead) and is skipped.
        best: Dict[int, float] = {start: 0.0}
        parent: Dict[int, int] = {start: start}
        heap: List[Tuple[float, float, int]] = [(h(start), -0.0, start)]
        out = self.out
        pop, push = heapq.heappop, heapq.heappush
        while heap:
            _, neg_g, v = pop(heap)
            g = -neg_g
            if g != best[v]:
                continue
            if v == goal:
                path = [v]
                while path[-1] != start:
                    path.append(parent[path[-1]])
                path.reverse()
                return g, path
            for t, c in out[v]:
                ng = g + c
                bt = best.get(t)
                if bt is None or ng < bt:
                    best[t] = ng
                    parent[t] = v
                    push(heap, (ng + h(t), -ng, t))
        raise PathError(f"the goal {goal} cannot be reached from the start {start}")
