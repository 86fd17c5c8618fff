"""What gzip saves on a large answer: a plan of 20 deliveries (21 stops with the depot) in a
city of E14's size, its route fetched over real HTTP on loopback with and without
`Accept-Encoding: gzip`, timed per request.

    python -m bench.http_gzip [--requests 20] [--seed 1]

Prints the bytes on the wire each way and the median fetch times (and their ratio), both
measured in the same run, alternating, over one keep-alive connection.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time

import httpx
import numpy as np

from app.cities.projection import LocalProjection
from bench.http_paths import CENTER, free_pairs, to_geojson
from bench.scenarios import table3_instance
from bench.server import AUTH, serve

DELIVERIES = 20


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.http_gzip")
    parser.add_argument("--requests", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    scenario = table3_instance("E14", args.seed)
    projection = LocalProjection(*CENTER)
    offset = scenario.size_m / 2
    points = [
        p for pair in free_pairs(scenario.buildings, scenario.size_m, 11, args.seed) for p in pair
    ]

    def position(point: np.ndarray) -> list[float]:
        lon, lat = projection.to_wgs84(np.array([point[0] - offset]), np.array([point[1] - offset]))
        return [float(lon[0]), float(lat[0])]

    with (
        tempfile.TemporaryDirectory() as scratch,
        serve({"PLANNER_DATABASE_URL": f"sqlite:///{scratch}/bench.db"}) as url,
        httpx.Client(base_url=url, timeout=120, headers=AUTH) as http,
    ):
        city_id = http.post("/v1/cities", json={"name": "E14", "center": list(CENTER)}).json()["id"]
        document = to_geojson(scenario.buildings, offset, projection)
        http.put(f"/v1/cities/{city_id}/buildings", json=document).raise_for_status()
        plan = http.post(
            "/v1/plans",
            json={
                "city_id": city_id,
                "vehicle": {"battery_wh": 5000},
                "depot": position(points[0]),
                "deliveries": [
                    {"id": f"d{i}", "location": position(p), "payload_kg": 0.2}
                    for i, p in enumerate(points[1 : DELIVERIES + 1])
                ],
            },
        )
        plan.raise_for_status()
        route = f"/v1/plans/{plan.json()['id']}/route"
        wire: dict[str, int] = {}
        times: dict[str, list[float]] = {"identity": [], "gzip": []}
        for _ in range(args.requests):
            for encoding in times:
                began = time.perf_counter()
                response = http.get(route, headers={"Accept-Encoding": encoding})
                times[encoding].append((time.perf_counter() - began) * 1000)
                response.raise_for_status()
                wire[encoding] = response.num_bytes_downloaded
    served = plan.json()["summary"]["served"]
    print(
        f"GET /v1/plans/{{id}}/route, {served} deliveries in E14 (seed {args.seed}), "
        f"{args.requests} fetches each way"
    )
    identity, packed = statistics.median(times["identity"]), statistics.median(times["gzip"])
    print(
        f"identity {wire['identity'] / 1e3:.0f} kB, median {identity:.1f} ms; gzip "
        f"{wire['gzip'] / 1e3:.0f} kB ({wire['gzip'] / wire['identity']:.1%}), median "
        f"{packed:.1f} ms (gzip / identity time {packed / identity:.2f})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
