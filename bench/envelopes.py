"""Benchmark: batched envelope fitting on real Tokyo buildings, speed and area.

    python -m bench.envelopes [--safety 5] [--sample 500] [--repeats 3]

For each Tokyo file in ../shared/data: buildings per second of `fit_envelopes` on the whole
city (best of the repeats, one process, numpy is single-threaded here), then on a random sample
the ratio of each envelope's area to the minimum-area ellipse this project fitted before
(Khachiyan's algorithm with Todd-Yildirim away steps, 1-5 ms per building, kept below only as
the yardstick, re-inverting its moment matrix where the original updated it in rank one).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import shapely

from core.airspace.envelope import fit_envelopes
from core.model import Building, FloatArray

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
FILES = ("tokyo-marunouchi-buildings.geojson", "tokyo-chiyoda-chuo-minato-buildings.geojson")
EARTH_RADIUS_M = 6_371_008.8


def load_buildings(path: Path) -> list[Building]:
    """Buildings of a GeoJSON file in local metres (equirectangular about the mean vertex, ample
    for a few km); invalid outlines are repaired, missing heights set to 10 m (the fit ignores
    heights)."""
    features = json.loads(path.read_text())["features"]
    shapes = np.array([shapely.geometry.shape(f["geometry"]) for f in features])
    lon0, lat0 = shapely.get_coordinates(shapes).mean(axis=0)
    metres = math.radians(1.0) * EARTH_RADIUS_M

    def project(lonlat: FloatArray) -> FloatArray:
        return np.column_stack(
            (
                (lonlat[:, 0] - lon0) * metres * math.cos(math.radians(lat0)),
                (lonlat[:, 1] - lat0) * metres,
            )
        )

    shapes = shapely.transform(shapes, project)
    invalid = ~shapely.is_valid(shapes)
    shapes[invalid] = shapely.make_valid(shapes[invalid])
    buildings = []
    for index, (shape, feature) in enumerate(zip(shapes, features, strict=True)):
        polygonal = shapely.union_all(
            [
                g
                for g in shapely.get_parts(shape)
                if isinstance(g, (shapely.Polygon, shapely.MultiPolygon))
            ]
        )
        if isinstance(polygonal, (shapely.Polygon, shapely.MultiPolygon)) and polygonal.area > 0:
            height = feature["properties"].get("measuredHeight") or 10.0
            buildings.append(Building(polygonal, float(height), str(index)))
    return buildings


def khachiyan_area(building: Building, r: float) -> float:
    """Area of the previous per-building envelope: the minimum-area ellipse (Khachiyan, 1 %
    tolerance) of the grown hull's extreme points in 32 directions, rescaled to contain the
    64-gons circumscribing the discs of radius r around the hull's vertices."""
    hull = shapely.get_coordinates(building.footprint.convex_hull)
    hull = np.unique(hull - hull.mean(axis=0), axis=0)
    angles = np.arange(32) * (2.0 * math.pi / 32)
    unit = np.column_stack((np.cos(angles), np.sin(angles)))
    points = np.unique(hull[np.argmax(hull @ unit.T, axis=0)] + r * unit, axis=0)
    center, shape = _khachiyan(points)
    ring_angles = (np.arange(64) + 0.5) * (2.0 * math.pi / 64)
    ring = (r / math.cos(math.pi / 64)) * np.column_stack(
        (np.cos(ring_angles), np.sin(ring_angles))
    )
    check = (hull[:, None, :] + ring[None, :, :]).reshape(-1, 2) - center
    worst = float(np.einsum("ij,jk,ik->i", check, shape, check).max())
    return math.pi * worst / math.sqrt(float(np.linalg.det(shape)))


def _khachiyan(points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centre and shape matrix of the near-minimum-area ellipse around `points`: Khachiyan's
    coordinate ascent with Todd-Yildirim away steps, from the Kumar-Yildirim start."""
    count = len(points)
    lifted = np.column_stack((points, np.ones(count)))
    principal = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)[2]
    projections = points @ np.vstack((np.eye(2), principal)).T
    start = np.unique(np.concatenate((projections.argmax(axis=0), projections.argmin(axis=0))))
    weights = np.zeros(count)
    weights[start] = 1.0 / len(start)
    for _ in range(2000):
        inverse = np.linalg.inv((lifted * weights[:, None]).T @ lifted)
        level = np.einsum("ij,jk,ik->i", lifted, inverse, lifted)
        far = int(np.argmax(level))
        if level[far] <= 3.0 * 1.01:
            break
        near = int(np.argmin(np.where(weights > 0.0, level, np.inf)))
        index = far if level[far] - 3.0 >= 3.0 - level[near] else near
        step = (level[index] - 3.0) / (3.0 * (level[index] - 1.0))
        if index == near:
            step = max(step, -weights[near] / (1.0 - weights[near]))
        weights = np.maximum(weights * (1.0 - step), 0.0)
        weights[index] += step
    center = weights @ points
    scatter = (points * weights[:, None]).T @ points - np.outer(center, center)
    shape = np.asarray(np.linalg.inv(scatter), dtype=np.float64) / 2.0
    return np.asarray(center, dtype=np.float64), shape


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--safety", type=float, default=5.0, help="safety distance r (m)")
    parser.add_argument("--sample", type=int, default=500, help="buildings compared in area")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    r = args.safety
    for name in FILES:
        path = DATA / name
        if not path.exists():
            print(f"{name}: not found in {DATA}, skipped")
            continue
        buildings = load_buildings(path)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            envelopes = fit_envelopes(buildings, r)
            times.append(time.perf_counter() - t0)
        best = min(times)
        print(
            f"{name}: {len(buildings)} buildings, r = {r} m: fit_envelopes {best:.3f} s, "
            f"{len(buildings) / best:,.0f} buildings/s"
        )
        rng = np.random.default_rng(0)
        sample = rng.choice(len(buildings), min(args.sample, len(buildings)), replace=False)
        reference = np.array([khachiyan_area(buildings[i], r) for i in sample])
        ours = np.array(
            [math.pi * envelopes[i].semi_major_m * envelopes[i].semi_minor_m for i in sample]
        )
        ratio = ours / reference
        quantiles = np.percentile(ratio, [0, 5, 25, 50, 75, 95, 99, 100])
        print(
            f"  area / previous on {len(sample)} buildings: mean {ratio.mean():.4f}; "
            + ", ".join(
                f"p{q} {v:.4f}"
                for q, v in zip((0, 5, 25, 50, 75, 95, 99, 100), quantiles, strict=True)
            )
        )


if __name__ == "__main__":
    main()
