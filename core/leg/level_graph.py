"""What is reachable at one altitude in a city: the corners round its envelopes and the clear
edges between them, built once and shared by every leg.

The visibility-graph fallback (`core.leg.visibility`) searches level paths through the corners
of polygons circumscribing the envelopes that stand at an altitude. In a dense city a leg's
graph has thousands of nodes, and checking its edges was nearly all of the slow tail of the
leg planner; the legs from one stop, and the legs of one city, met the same edges again and
again. A `LevelGraph` holds the corners of every envelope of a layer standing at one altitude
(for one set of margins) and, for each corner, its clear edges to its NEIGHBOURS nearest
corners within MAX_EDGE_M, checked in batches the first time a leg needs them and kept for
every later leg (`level_graph` keeps a few graphs per layer).

Edges are checked with a checker of the layer's margins that exempts nothing and keeps out of
nothing but the envelopes: every envelope is an obstacle. A leg's own checker is never
stricter for edges between corners (its exemptions only relax the rule near its ends, and
its keep-outs are checked on the path it finds, see `core.leg.visibility`), so an edge clear
here is clear for the leg.
"""

from __future__ import annotations

import math
import threading
import weakref
from collections import OrderedDict

import numpy as np
from scipy.spatial import cKDTree

from core.airspace.checker import AirspaceChecker, Margins
from core.airspace.obstacles import EnvelopeLayer
from core.model import FloatArray

POLYGON_SIDES = 8
"""Corners of the polygon circumscribing each grown envelope."""
MAX_EDGE_M = 250.0
"""Longest edge of a dense graph (longer ones are nearly always blocked in a city, and a path
is pulled taut afterwards)."""
NEIGHBOURS = 32
"""Each corner is joined to (at most) this many nearest corners within MAX_EDGE_M: in a dense
city the edges to farther ones are blocked by the nearer ones' envelopes, and checking them
was most of the cost of a graph."""
GRAPHS_PER_LAYER = 8
"""Graphs kept per envelope layer (altitudes and margins differ between requests)."""


class LevelGraph:
    """Corner nodes round the envelopes of a layer standing at one altitude, and their clear
    edges up to MAX_EDGE_M (filled in lazily, thread-safe)."""

    def __init__(
        self, layer: EnvelopeLayer, margins: Margins, altitude_m: float, clearance_m: float
    ) -> None:
        self.altitude_m = altitude_m
        self.margins = margins
        standing = np.flatnonzero(layer.top + margins.top_m > altitude_m)
        xy = _corners(layer, standing, margins.grow_m + clearance_m)
        owner = np.repeat(standing, POLYGON_SIDES)
        checker = AirspaceChecker(layer, margins, math.inf)
        clear = checker.points_clear(np.column_stack([xy, np.full(len(xy), altitude_m)]))
        self.xy: FloatArray = xy[clear]
        self.envelope: np.ndarray = owner[clear]
        """The envelope each node is a corner of."""
        self.corner: np.ndarray = np.tile(np.arange(POLYGON_SIDES), len(standing))[clear]
        """Which corner of its envelope's polygon each node is."""
        self._tree = cKDTree(self.xy) if len(self.xy) else None
        self._edges: list[np.ndarray | None] = [None] * len(self.xy)
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self.xy)

    def edges_among(self, layer: EnvelopeLayer, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The clear edges (u < v, as positions in `nodes`) between the given nodes (`layer`
        is the one the graph was made for: the graph keeps no reference to it, so that the
        cache, keyed by the layer, lets it go)."""
        self._fill(layer, nodes)
        position = np.full(len(self.xy), -1, dtype=np.int64)
        position[nodes] = np.arange(len(nodes))
        found = [self._edges[node] for node in nodes.tolist()]
        if not found:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        rows = np.repeat(np.arange(len(nodes)), [len(f) for f in found if f is not None])
        cols = position[np.concatenate([f for f in found if f is not None])]
        keep = cols > rows
        return rows[keep], cols[keep]

    def _fill(self, layer: EnvelopeLayer, nodes: np.ndarray) -> None:
        """Check, in one batch, the edges of the given nodes not checked yet."""
        missing = [n for n in nodes.tolist() if self._edges[n] is None]
        if not missing or self._tree is None:
            return
        count = min(NEIGHBOURS + 1, len(self.xy))
        _, near = self._tree.query(self.xy[missing], k=count, distance_upper_bound=MAX_EDGE_M)
        near = np.asarray(near, dtype=np.int64).reshape(len(missing), count)
        rows = np.repeat(np.asarray(missing, dtype=np.int64), count)
        cols = near.ravel()
        # Not to itself, nor (found), nor across its own polygon: the chord between two
        # corners of one envelope that are not neighbours on its polygon crosses the envelope.
        keep = (cols < len(self.xy)) & (cols != rows)
        rows, cols = rows[keep], cols[keep]
        same = self.envelope[rows] == self.envelope[cols]
        apart = np.abs(self.corner[rows] - self.corner[cols])
        keep = ~same | (apart == 1) | (apart == POLYGON_SIDES - 1)
        rows, cols = rows[keep], cols[keep]
        z = np.full((len(rows), 1), self.altitude_m)
        ends = np.hstack([self.xy[rows], z, self.xy[cols], z])
        clear = AirspaceChecker(layer, self.margins, math.inf).segments_clear(ends)
        rows, cols = rows[clear], cols[clear]
        order = np.argsort(rows, kind="stable")
        rows, cols = rows[order], cols[order]
        bounds = (
            np.searchsorted(rows, missing, side="left"),
            np.searchsorted(rows, missing, side="right"),
        )
        with self._lock:
            for node, lo, hi in zip(missing, *bounds, strict=True):
                if self._edges[node] is None:
                    self._edges[node] = cols[lo:hi]


def _corners(layer: EnvelopeLayer, envelopes: np.ndarray, grow_m: float) -> FloatArray:
    """The corners (POLYGON_SIDES per envelope, counter-clockwise) of the polygons
    circumscribing the envelopes grown by `grow_m`: the images of a regular polygon round the
    unit circle (as `core.leg.waypoints.ellipse_polygon`)."""
    radius = 1.0 / math.cos(math.pi / POLYGON_SIDES)
    angle = 2.0 * math.pi * np.arange(POLYGON_SIDES) / POLYGON_SIDES
    u, v = radius * np.cos(angle), radius * np.sin(angle)
    a = (layer.a[envelopes] + grow_m)[:, None]
    b = (layer.b[envelopes] + grow_m)[:, None]
    c, s = layer.cos[envelopes][:, None], layer.sin[envelopes][:, None]
    du, dv = u[None, :] * a, v[None, :] * b
    x = layer.cx[envelopes][:, None] + du * c - dv * s
    y = layer.cy[envelopes][:, None] + du * s + dv * c
    return np.column_stack([x.ravel(), y.ravel()])


_GRAPHS: weakref.WeakKeyDictionary[EnvelopeLayer, OrderedDict[tuple[float, ...], LevelGraph]] = (
    weakref.WeakKeyDictionary()
)
_GRAPHS_LOCK = threading.Lock()


def level_graph(
    layer: EnvelopeLayer, margins: Margins, altitude_m: float, clearance_m: float
) -> LevelGraph:
    """The layer's graph for these margins, altitude and corner clearance: made on first use,
    then shared (the few most recently used per layer are kept)."""
    key = (margins.grow_m, margins.hard_m, margins.top_m, altitude_m, clearance_m)
    with _GRAPHS_LOCK:
        graphs = _GRAPHS.setdefault(layer, OrderedDict())
        graph = graphs.get(key)
        if graph is not None:
            graphs.move_to_end(key)
            return graph
    graph = LevelGraph(layer, margins, altitude_m, clearance_m)
    with _GRAPHS_LOCK:
        graphs = _GRAPHS.setdefault(layer, OrderedDict())
        graph = graphs.setdefault(key, graph)
        while len(graphs) > GRAPHS_PER_LAYER:
            graphs.popitem(last=False)
    return graph
