"""A bounded load test of the HTTP service on loopback (issue 5).

    python -m bench.load [--duration 60] [--clients 20] [--buildings 1000] [--upload-every 10]
                         [--database-url URL] [--database-schema NAME]

Starts uvicorn (one process) on a free 127.0.0.1 port with a fresh SQLite file (or the given
PostgreSQL database), creates an operator and a dispatcher key, uploads a synthetic city of
`--buildings` blocks and a vehicle, then for `--duration` seconds runs `--clients` dispatch
threads, each posting alternately `POST /v1/paths` and `POST /v1/plans` (with an
Idempotency-Key) between random street crossings, while an operator thread re-uploads the
buildings every `--upload-every` seconds with `If-Match` (each version with other heights, so
a path planned in one version and checked against another would show it).

Afterwards, away from the timed window, every returned path and plan leg is checked with the
core's verifier (`core.verify.verify_path`) against the buildings of the version it records,
and every plan is read back and compared. Reports errors by status and code, unsafe paths,
inconsistent plans, throughput and p50/p99 latency per endpoint. Nothing leaves loopback.
"""

from __future__ import annotations

import argparse
import secrets
import statistics
import sys
import tempfile
import threading
import time
import uuid
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import shapely
from shapely.geometry import shape

from app.cities.projection import LocalProjection
from bench.server import serve
from core.model import Building
from core.verify import PrismSet, verify_path

CENTER = (24.9384, 60.1699)
SPACING_M = 60.0
SAFETY_M = 5.0
SLACK_M = 0.05


@dataclass
class Results:
    latencies: dict[str, list[float]] = field(default_factory=lambda: {"path": [], "plan": []})
    statuses: Counter[str] = field(default_factory=Counter)
    paths: list[dict[str, Any]] = field(default_factory=list)
    plans: list[dict[str, Any]] = field(default_factory=list)
    uploads: list[tuple[int, float]] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)


def city_document(count: int, version_seed: int) -> dict[str, Any]:
    """`count` blocks on a square grid, 20-35 m wide, 10-60 m tall (heights vary by seed)."""
    side = int(np.ceil(np.sqrt(count)))
    projection = LocalProjection(*CENTER)
    rng = np.random.default_rng(version_seed)
    features = []
    origin = -SPACING_M * (side - 1) / 2
    for k in range(count):
        i, j = divmod(k, side)
        width = 20.0 + 15.0 * ((k * 7) % 11) / 10
        x, y = origin + i * SPACING_M - width / 2, origin + j * SPACING_M - width / 2
        xs = np.array([x, x + width, x + width, x, x])
        ys = np.array([y, y, y + width, y + width, y])
        lon, lat = projection.to_wgs84(xs, ys)
        features.append(
            {
                "type": "Feature",
                "id": f"b{k}",
                "geometry": {
                    "type": "Polygon",
                    "coordinates": [[[float(a), float(b)] for a, b in zip(lon, lat, strict=True)]],
                },
                "properties": {"height": float(rng.uniform(10, 60))},
            }
        )
    return {"type": "FeatureCollection", "features": features}


def crossings(count: int) -> list[list[float]]:
    """Street crossings between the blocks (always clear of every building)."""
    side = int(np.ceil(np.sqrt(count)))
    projection = LocalProjection(*CENTER)
    origin = -SPACING_M * (side - 1) / 2 - SPACING_M / 2
    points = []
    for i in range(1, side):
        for j in range(1, side):
            lon, lat = projection.to_wgs84(
                np.array([origin + i * SPACING_M]), np.array([origin + j * SPACING_M])
            )
            points.append([float(lon[0]), float(lat[0])])
    return points


def prisms_of(document: dict[str, Any]) -> PrismSet:
    projection = LocalProjection(*CENTER)
    geometries = np.array([shape(f["geometry"]) for f in document["features"]], dtype=object)
    local = projection.geometries_to_local(geometries)
    assert all(shapely.is_valid(g) for g in local)
    return PrismSet(
        [
            Building(g, float(f["properties"]["height"]), str(f["id"]))
            for g, f in zip(local, document["features"], strict=True)
        ]
    )


def to_local(coordinates: list[list[float]]) -> np.ndarray:
    points = np.asarray(coordinates, dtype=float)
    x, y = LocalProjection(*CENTER).to_local(points[:, 0], points[:, 1])
    return np.column_stack([x, y, points[:, 2]])


def percentile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    return float(np.percentile(np.asarray(values), q))


def dispatch(
    url: str,
    key: str,
    city_id: str,
    vehicle_id: str,
    points: list[list[float]],
    seed: int,
    stop_at: float,
    results: Results,
) -> None:
    rng = np.random.default_rng(seed)
    headers = {"Authorization": f"Bearer {key}"}
    with httpx.Client(base_url=url, headers=headers, timeout=60) as http:
        turn = seed
        while time.monotonic() < stop_at:
            turn += 1
            chosen = [points[int(k)] for k in rng.choice(len(points), size=4, replace=False)]
            if turn % 2:
                kind, path = "path", "/v1/paths"
                body: dict[str, Any] = {
                    "city_id": city_id,
                    "vehicle_id": vehicle_id,
                    "start": chosen[0],
                    "goal": chosen[1],
                    "payload_kg": 1.0,
                }
                extra: dict[str, str] = {}
            else:
                kind, path = "plan", "/v1/plans"
                body = {
                    "city_id": city_id,
                    "vehicle_id": vehicle_id,
                    "depot": chosen[0],
                    "deliveries": [
                        {"id": f"d{n}", "location": chosen[n], "payload_kg": 0.5} for n in (1, 2, 3)
                    ],
                }
                extra = {"Idempotency-Key": str(uuid.uuid4())}
            began = time.perf_counter()
            try:
                response = http.post(path, json=body, headers=extra)
            except httpx.TransportError as exc:
                with results.lock:
                    results.statuses[f"{kind} transport {type(exc).__name__}"] += 1
                continue
            elapsed = time.perf_counter() - began
            ok = response.status_code in (200, 201)
            code = "" if ok else response.json().get("code", "")
            with results.lock:
                results.statuses[f"{kind} {response.status_code} {code}".strip()] += 1
                if ok:
                    results.latencies[kind].append(elapsed)
                    (results.paths if kind == "path" else results.plans).append(response.json())


def operate(
    url: str,
    key: str,
    city_id: str,
    count: int,
    every_s: float,
    stop_at: float,
    documents: dict[int, dict[str, Any]],
    results: Results,
) -> None:
    headers = {"Authorization": f"Bearer {key}"}
    with httpx.Client(base_url=url, headers=headers, timeout=120) as http:
        etag = http.get(f"/v1/cities/{city_id}/buildings", params={"limit": 1}).headers["ETag"]
        next_at = time.monotonic() + every_s
        while next_at < stop_at:
            time.sleep(max(0.0, next_at - time.monotonic()))
            next_at += every_s
            version = int(etag.strip('"')) + 1
            document = city_document(count, version)
            documents[version] = document
            began = time.perf_counter()
            response = http.put(
                f"/v1/cities/{city_id}/buildings", json=document, headers={"If-Match": etag}
            )
            with results.lock:
                results.statuses[f"upload {response.status_code}"] += 1
                if response.status_code == 200:
                    results.uploads.append((version, time.perf_counter() - began))
                    etag = response.headers["ETag"]
                    assert response.json()["version"] == version


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.load")
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--buildings", type=int, default=1000)
    parser.add_argument("--upload-every", type=float, default=10.0)
    parser.add_argument("--database-url", default=None)
    parser.add_argument("--database-schema", default=None)
    args = parser.parse_args(argv)

    admin_key = "load-" + secrets.token_urlsafe(24)
    workdir = Path(tempfile.mkdtemp(prefix="planner-load-"))
    environment = {
        "PLANNER_DATABASE_URL": args.database_url or f"sqlite:///{workdir / 'load.db'}",
        "PLANNER_ADMIN_API_KEY": admin_key,
    }
    if args.database_schema:
        environment["PLANNER_DATABASE_SCHEMA"] = args.database_schema
    results = Results()
    documents: dict[int, dict[str, Any]] = {}
    with serve(environment, log_path=workdir / "server.log") as url:
        with httpx.Client(
            base_url=url, timeout=120, headers={"Authorization": f"Bearer {admin_key}"}
        ) as http:
            keys = {
                role: http.post("/v1/keys", json={"role": role, "tenant": "load"}).json()["key"]
                for role in ("operator", "dispatcher")
            }
            operator = {"Authorization": f"Bearer {keys['operator']}"}
            city_id = http.post(
                "/v1/cities", json={"name": "load", "center": list(CENTER)}, headers=operator
            ).json()["id"]
            documents[1] = city_document(args.buildings, 1)
            upload = http.put(
                f"/v1/cities/{city_id}/buildings", json=documents[1], headers=operator
            )
            assert upload.status_code == 200, upload.text
            vehicle_id = http.post("/v1/vehicles", json={}, headers=operator).json()["id"]
        points = crossings(args.buildings)
        warm = httpx.post(  # wait for the first version's index outside the timed window
            f"{url}/v1/paths",
            timeout=120,
            headers={"Authorization": f"Bearer {keys['dispatcher']}"},
            json={
                "city_id": city_id,
                "vehicle_id": vehicle_id,
                "start": points[0],
                "goal": points[-1],
            },
        )
        assert warm.status_code == 200, warm.text

        started = time.monotonic()
        stop_at = started + args.duration
        threads = [
            threading.Thread(
                target=dispatch,
                args=(url, keys["dispatcher"], city_id, vehicle_id, points, seed, stop_at, results),
            )
            for seed in range(args.clients)
        ]
        threads.append(
            threading.Thread(
                target=operate,
                args=(
                    url,
                    keys["operator"],
                    city_id,
                    args.buildings,
                    args.upload_every,
                    stop_at,
                    documents,
                    results,
                ),
            )
        )
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        wall_s = time.monotonic() - started

        prisms = {version: prisms_of(doc) for version, doc in documents.items()}
        unsafe, unknown_version, legs_checked = 0, 0, 0
        for feature in results.paths:
            version = feature["properties"]["city_version"]
            if version not in prisms:
                unknown_version += 1
                continue
            report = verify_path(
                to_local(feature["geometry"]["coordinates"]), prisms[version], vertical_ends=True
            )
            legs_checked += 1
            unsafe += report.min_clearance_m < SAFETY_M - SLACK_M
        inconsistent = 0
        with httpx.Client(
            base_url=url, timeout=60, headers={"Authorization": f"Bearer {keys['dispatcher']}"}
        ) as http:
            for plan in results.plans:
                version = plan["city_version"]
                stored = http.get(f"/v1/plans/{plan['id']}").json()
                if stored != plan or version not in prisms:
                    inconsistent += 1
                    continue
                for leg in plan["route"]["features"]:
                    if leg["geometry"]["type"] != "LineString":
                        continue
                    report = verify_path(
                        to_local(leg["geometry"]["coordinates"]),
                        prisms[version],
                        vertical_ends=True,
                    )
                    legs_checked += 1
                    if report.min_clearance_m < SAFETY_M - SLACK_M:
                        unsafe += 1
                        inconsistent += 1
                        break

    errors = {
        k: v
        for k, v in results.statuses.items()
        if not (k.startswith(("path 200", "plan 201", "upload 200")))
    }
    versions = sorted(
        {f["properties"]["city_version"] for f in results.paths}
        | {p["city_version"] for p in results.plans}
    )
    print(
        f"load: {args.clients} dispatch clients, {args.buildings} buildings, "
        f"{wall_s:.1f} s, uploads every {args.upload_every:g} s "
        f"({environment['PLANNER_DATABASE_URL'].split(':')[0]})"
    )
    for kind in ("path", "plan"):
        lat = results.latencies[kind]
        print(
            f"  {kind:5s}: {len(lat):5d} ok, {len(lat) / wall_s:6.1f}/s, "
            f"p50 {percentile(lat, 50) * 1000:7.1f} ms, p99 {percentile(lat, 99) * 1000:7.1f} ms, "
            f"max {max(lat, default=float('nan')) * 1000:7.1f} ms"
        )
    total_ok = sum(len(v) for v in results.latencies.values())
    print(f"  total: {total_ok / wall_s:.1f} requests/s")
    print(
        f"  uploads: {len(results.uploads)} ok "
        f"({', '.join(f'v{v} {s:.2f} s' for v, s in results.uploads)})"
    )
    print(f"  versions seen in answers: {versions}")
    print(f"  errors: {sum(errors.values())} {dict(errors) if errors else ''}")
    print(
        f"  legs verified: {legs_checked}; unsafe: {unsafe}; "
        f"plans inconsistent with their version: {inconsistent}; unknown versions: "
        f"{unknown_version}"
    )
    if results.latencies["path"]:
        print(f"  path median {statistics.median(results.latencies['path']) * 1000:.1f} ms")
    return 0 if not errors and not unsafe and not inconsistent else 1


if __name__ == "__main__":
    sys.exit(main())
