"""Prepared geometry for threads: each thread prepares its own copy, none is shared.

GEOS prepared geometries are not thread-safe: a prepared polygon builds its point locator and
segment index lazily, on the first predicate that needs them, so two threads testing one shared
prepared geometry at once can both build them and corrupt the heap ("unaligned tcache chunk",
a general protection fault: the service died so with four fixed-wing plans in flight). shapely
prepares a geometry in place on its own, too (`contains_xy` and `intersects_xy` call
`shapely.prepare` on a scalar geometry), so an unprepared geometry shared between threads is no
safer if it ever meets those functions.

The rule in `core`: a geometry shared between threads (a city's coverage, the buildings of an
`ObstacleIndex`) is never prepared and never handed to a predicate that prepares it; what needs
the speed of a prepared geometry asks `prepared_copy` for the calling thread's own copy. Plain
distances (`shapely.distance`) and STRtree queries (shapely builds the tree when it is made)
read shared geometry safely.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import TypeVar

import shapely
from shapely.geometry.base import BaseGeometry

G = TypeVar("G", bound=BaseGeometry)

COPIES_PER_THREAD = 16
"""Prepared copies one thread keeps (the most recently used): a city's coverage is asked for
by every path and plan in it, so its copy is made once per thread, not once per request."""

_local = threading.local()


def prepared_copy(geometry: G) -> G:
    """This thread's own prepared copy of `geometry` (equal to it, coordinate for coordinate),
    made on first use and kept while it is among the thread's `COPIES_PER_THREAD` most recent.
    `geometry` itself is only read."""
    copies: OrderedDict[int, tuple[BaseGeometry, BaseGeometry]] | None = getattr(
        _local, "copies", None
    )
    if copies is None:
        copies = OrderedDict()
        _local.copies = copies
    key = id(geometry)
    found = copies.get(key)
    # The original is held with its copy, so its id cannot be reused while the entry lives.
    if found is not None and found[0] is geometry:
        copies.move_to_end(key)
        cached: G = found[1]
        return cached
    copy: G = shapely.from_wkb(shapely.to_wkb(geometry))
    shapely.prepare(copy)
    copies[key] = (geometry, copy)
    while len(copies) > COPIES_PER_THREAD:
        copies.popitem(last=False)
    return copy
