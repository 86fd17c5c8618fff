"""One budget and fair sharing, over real HTTP on loopback.

    python -m bench.budget [--runs 5] [--budget 2] [--busy 6]

Starts uvicorn (SQLite, PLANNER_PLANNING_CONCURRENCY=2, PLANNER_PLANNING_TIME_BUDGET_S =
--budget) and uploads two cities: a slow grid (144 blocks 25 m wide, taller than the ceiling,
in 15 m streets, where one leg takes the leg planner about a second) for tenant A, and a
3 x 3 grid for tenant B. Then:

1. Budget: `--runs` plans of three deliveries between street crossings inside the slow grid,
   one at a time; prints each answer's time past the budget (median, max) and the statuses.
2. Fair sharing: tenant B posts 20 short paths alone (the baseline), then again while tenant
   A keeps `--busy` slow plans in flight; prints B's median and max latency in both and their
   ratio, and A's answers (statuses, worst time past the budget).
3. The leg planner alone, in process, in the same grid: how far a leg runs past its own
   budget (budgets 0.05-2 s, both vehicle kinds, three legs each), median and max. This is
   what the service's 0.25 s slack must cover.

Only settings-level budgets are used, so the same command runs against older checkouts.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from app.cities.projection import LocalProjection
from bench.server import AUTH, serve
from core.airspace.obstacles import ObstacleIndex
from core.leg.planner import plan_leg
from core.model import Building, PlanningParams, Vehicle

CENTER = (24.9384, 60.1699)
PROJECTION = LocalProjection(*CENTER)


def lonlat(x_m: float, y_m: float) -> list[float]:
    lon, lat = PROJECTION.to_wgs84(np.array([x_m]), np.array([y_m]))
    return [float(lon[0]), float(lat[0])]


def blocks(origin_m: float, spacing_m: float, count: int, size_m: float, height_m: float) -> Any:
    features = []
    for i in range(count):
        for j in range(count):
            x, y = origin_m + i * spacing_m, origin_m + j * spacing_m
            ring = [lonlat(*p) for p in ((x, y), (x + size_m, y), (x + size_m, y + size_m))]
            ring += [lonlat(x, y + size_m), ring[0]]
            features.append(
                {
                    "type": "Feature",
                    "id": f"b{i}-{j}",
                    "properties": {"height": height_m},
                    "geometry": {"type": "Polygon", "coordinates": [ring]},
                }
            )
    return {"type": "FeatureCollection", "features": features}


def city(client: httpx.Client, headers: dict[str, str], document: Any) -> str:
    city_id: str = client.post(
        "/v1/cities", json={"name": "bench", "center": list(CENTER)}, headers=headers
    ).json()["id"]
    client.put(f"/v1/cities/{city_id}/buildings", json=document, headers=headers)
    return city_id


def slow_plan(city_id: str) -> dict[str, Any]:
    return {
        "city_id": city_id,
        "vehicle": {},
        "depot": lonlat(-207.5, -207.5),
        "deliveries": [
            {"id": "ne", "location": lonlat(152.5, 152.5), "payload_kg": 1.0},
            {"id": "se", "location": lonlat(152.5, -207.5), "payload_kg": 1.0},
            {"id": "mid", "location": lonlat(-7.5, -7.5), "payload_kg": 1.0},
        ],
    }


def timed(client: httpx.Client, path: str, body: Any, headers: dict[str, str]) -> tuple[int, float]:
    began = time.monotonic()
    response = client.post(path, json=body, headers=headers)
    return response.status_code, time.monotonic() - began


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--budget", type=float, default=2.0)
    parser.add_argument("--busy", type=int, default=6)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        environment = {
            "PLANNER_DATABASE_URL": f"sqlite:///{Path(folder) / 'bench.db'}",
            "PLANNER_PLANNING_CONCURRENCY": "2",
            "PLANNER_PLANNING_TIME_BUDGET_S": str(args.budget),
        }
        with serve(environment, log_path=Path(folder) / "server.log") as url:
            run(url, args)
    leg_overshoot()


def leg_overshoot() -> None:
    import shapely

    grid = ObstacleIndex(
        [
            Building(shapely.box(x, y, x + 25, y + 25), 150.0, f"b{i}-{j}")
            for i in range(12)
            for j in range(12)
            for x, y in [(-240.0 + 40 * i, -240.0 + 40 * j)]
        ]
    )
    grid.layer(5.0)
    legs = [
        ((-250.0, -250.0, 0.0), (245.0, 245.0, 0.0)),
        ((-250.0, -7.0, 0.0), (245.0, 12.5, 0.0)),
        ((-207.5, -207.5, 0.0), (152.5, 152.5, 0.0)),
    ]
    over = []
    for vertical in (True, False):
        for budget_s in (0.05, 0.2, 0.5, 0.8, 1.2, 1.6, 2.0):
            for start, goal in legs:
                params = PlanningParams(time_budget_s=budget_s)
                began = time.monotonic()
                plan_leg(start, goal, grid, Vehicle(vertical_takeoff=vertical), params, 1.0)
                over.append(time.monotonic() - began - budget_s)
    print(
        f"leg planner past its own budget ({len(over)} legs): median "
        f"{statistics.median(over):+.3f} s, max {max(over):+.3f} s"
    )


def run(url: str, args: argparse.Namespace) -> None:
    with httpx.Client(base_url=url, headers=AUTH, timeout=120) as client:
        key = client.post("/v1/keys", json={"role": "admin", "tenant": "other"}).json()["key"]
        tenant_b = {"Authorization": f"Bearer {key}"}
        slow_city = city(client, AUTH, blocks(-240.0, 40.0, 12, 25.0, 150.0))
        quick_city = city(client, tenant_b, blocks(-115.0, 100.0, 3, 30.0, 30.0))
        client.post("/v1/plans", json=slow_plan(slow_city))  # the first builds the layer
        over = []
        statuses: Counter[int] = Counter()
        for _ in range(args.runs):
            status, elapsed_s = timed(client, "/v1/plans", slow_plan(slow_city), AUTH)
            statuses[status] += 1
            over.append(elapsed_s - args.budget)
        print(
            f"slow-grid plans, budget {args.budget:g} s, {args.runs} runs: time past the budget "
            f"median {statistics.median(over):+.3f} s, max {max(over):+.3f} s; "
            f"statuses {dict(statuses)}"
        )

        short = {
            "city_id": quick_city,
            "vehicle": {},
            "start": lonlat(-160, -160),
            "goal": lonlat(150, 0),
        }
        timed(client, "/v1/paths", short, tenant_b)  # waits for the city's index
        alone = [timed(client, "/v1/paths", short, tenant_b)[1] for _ in range(20)]
        stop = threading.Event()
        answers: list[tuple[int, float]] = []

        def keep_busy() -> None:
            with httpx.Client(base_url=url, headers=AUTH, timeout=120) as own:
                while not stop.is_set():
                    answers.append(timed(own, "/v1/plans", slow_plan(slow_city), AUTH))

        workers = [threading.Thread(target=keep_busy) for _ in range(args.busy)]
        for worker in workers:
            worker.start()
        time.sleep(1.0)
        loaded = [timed(client, "/v1/paths", short, tenant_b)[1] for _ in range(20)]
        stop.set()
        for worker in workers:
            worker.join()
    med_alone, med_loaded = statistics.median(alone), statistics.median(loaded)
    print(
        f"tenant B short paths: alone median {med_alone * 1000:.0f} ms (max "
        f"{max(alone) * 1000:.0f}); while A keeps {args.busy} slow plans in flight median "
        f"{med_loaded * 1000:.0f} ms (max {max(loaded) * 1000:.0f}); ratio "
        f"{med_loaded / med_alone:.1f}"
    )
    worst = max(elapsed_s for _, elapsed_s in answers) - args.budget
    print(
        f"tenant A: {len(answers)} answers, statuses "
        f"{dict(Counter(status for status, _ in answers))}, worst time past the budget "
        f"{worst:+.3f} s"
    )


if __name__ == "__main__":
    main()
