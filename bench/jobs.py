"""Plan jobs through the queue: 1 worker against 2 (issue 15).

    python -m bench.jobs [--jobs 200] [--deliveries 3] [--buildings 400]
                         [--database-url postgresql+psycopg://postgres@127.0.0.1:5432/test]

Starts a redis-server of its own on a free loopback port (no persistence), makes a fresh
PostgreSQL schema (dropped afterwards), serves the API with uvicorn on a free port with
PLANNER_BROKER_URL set, uploads a synthetic city and a vehicle, then for 1 and for 2 Celery
worker processes (`celery -A app.worker worker -c 1` each; warmed with one job per worker so
each has built its obstacle index) submits `--jobs` plan jobs at once (`Prefer:
respond-async`, `--deliveries` street crossings each) and waits until all are finished.
Figures come from the job rows (the source of truth): throughput over the makespan (first
submission to last finish), queue latency (claim minus submission) p50/p99, and the service
time of a job (finish minus claim). Then the rows and bytes written per job on PostgreSQL,
and an estimate of what 100,000 jobs a day need. Nothing leaves loopback.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx
from sqlalchemy import Engine, select, text

from app.db.engine import build_engine
from app.db.migrate import upgrade_to_head
from app.jobs.models import PlanJob
from app.settings import Settings
from bench.load import city_document, crossings, percentile
from bench.server import AUTH, ROOT, serve

DEFAULT_DATABASE_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
JOBS_PER_DAY = 100_000
PEAK_FACTOR = 3.0
TARGET_UTILISATION = 0.7


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port: int = probe.getsockname()[1]
        return port


@contextmanager
def redis_server() -> Iterator[str]:
    binary = shutil.which("redis-server")
    if binary is None:
        raise SystemExit("redis-server is not installed (apt-get install redis-server)")
    port = free_port()
    process = subprocess.Popen(
        [binary, "--port", str(port), "--bind", "127.0.0.1", "--save", "", "--appendonly", "no"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=1):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)
        yield f"redis://127.0.0.1:{port}/0"
    finally:
        process.kill()
        process.wait(timeout=30)


@contextmanager
def schema(url: str) -> Iterator[dict[str, str]]:
    name = f"bench_jobs_{os.getpid()}"
    admin = build_engine(Settings(database_url=url))
    with admin.begin() as connection:
        connection.execute(text(f'DROP SCHEMA IF EXISTS "{name}" CASCADE'))
        connection.execute(text(f'CREATE SCHEMA "{name}"'))
    engine = build_engine(Settings(database_url=url, database_schema=name))
    upgrade_to_head(engine)
    engine.dispose()
    try:
        yield {"PLANNER_DATABASE_URL": url, "PLANNER_DATABASE_SCHEMA": name}
    finally:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA IF EXISTS "{name}" CASCADE'))
        admin.dispose()


@contextmanager
def workers(count: int, environment: dict[str, str]) -> Iterator[None]:
    processes = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "celery",
                "-A",
                "app.worker",
                "worker",
                "-c",
                "1",
                "-n",
                f"bench{n}@%h",
                "--loglevel",
                "WARNING",
                "--without-gossip",
                "--without-mingle",
                "--without-heartbeat",
            ],
            cwd=ROOT,
            env={**os.environ, **environment},
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        for n in range(count)
    ]
    try:
        yield
    finally:
        for process in processes:
            os.killpg(process.pid, signal.SIGTERM)
        for process in processes:
            try:
                process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=30)


@dataclass(frozen=True)
class Run:
    workers: int
    jobs: int
    makespan_s: float
    queue_latency_s: list[float]
    service_s: list[float]

    @property
    def throughput(self) -> float:
        return self.jobs / self.makespan_s


def submit(
    http: httpx.Client,
    city: dict[str, str],
    points: list[list[float]],
    n: int,
    deliveries: int,
    seed: int,
) -> list[str]:
    rng = random.Random(seed)
    ids = []
    for number in range(n):
        chosen = rng.sample(points, deliveries + 1)
        body = {
            "city_id": city["city_id"],
            "vehicle_id": city["vehicle_id"],
            "depot": chosen[0],
            "deliveries": [
                {"id": f"d{k}", "location": p, "payload_kg": 0.5} for k, p in enumerate(chosen[1:])
            ],
            "options": {"seed": number},
        }
        response = http.post("/v1/plans", json=body, headers={"Prefer": "respond-async"})
        if response.status_code != 202:
            raise RuntimeError(f"submission answered {response.status_code}: {response.text}")
        ids.append(response.json()["id"])
    return ids


def wait_finished(engine: Engine, ids: list[str], timeout_s: float) -> list[PlanJob]:
    deadline = time.monotonic() + timeout_s
    with engine.connect() as connection:
        while True:
            rows = connection.execute(select(PlanJob).where(PlanJob.id.in_(ids))).all()
            if all(row.finished_at is not None for row in rows) and len(rows) == len(ids):
                return rows
            if time.monotonic() > deadline:
                raise RuntimeError("jobs did not finish in time")
            connection.rollback()
            time.sleep(0.5)


def measure(
    engine: Engine,
    http: httpx.Client,
    city: dict[str, str],
    points: list[list[float]],
    count: int,
    args: argparse.Namespace,
    environment: dict[str, str],
) -> Run:
    with workers(count, environment):
        warm = submit(http, city, points, 2 * count, args.deliveries, seed=1000 + count)
        wait_finished(engine, warm, timeout_s=600)
        ids = submit(http, city, points, args.jobs, args.deliveries, seed=count)
        rows = wait_finished(engine, ids, timeout_s=3600)
    failed = [row for row in rows if row.status != "succeeded"]
    if failed:
        raise RuntimeError(f"{len(failed)} jobs did not succeed: {failed[0].problem_json}")
    first = min(row.created_at for row in rows)
    last = max(row.finished_at for row in rows if row.finished_at is not None)
    return Run(
        workers=count,
        jobs=len(rows),
        makespan_s=(last - first).total_seconds(),
        queue_latency_s=[(r.started_at - r.created_at).total_seconds() for r in rows],
        service_s=[(r.finished_at - r.started_at).total_seconds() for r in rows],
    )


def storage_per_job(engine: Engine, schema_name: str, jobs: int) -> tuple[float, float]:
    """(rows inserted or updated, bytes on disk) per job, from PostgreSQL's own statistics."""
    time.sleep(1.5)  # table statistics are flushed about once a second
    with engine.connect() as connection:
        writes = connection.execute(
            text(
                "SELECT coalesce(sum(n_tup_ins + n_tup_upd), 0) FROM pg_stat_user_tables "
                "WHERE schemaname = :s AND relname IN ('plan_jobs', 'plans')"
            ),
            {"s": schema_name},
        ).scalar()
        size = connection.execute(
            text("SELECT pg_total_relation_size(:j) + pg_total_relation_size(:p)"),
            {"j": f'"{schema_name}".plan_jobs', "p": f'"{schema_name}".plans'},
        ).scalar()
    return float(writes or 0) / jobs, float(size or 0) / jobs


def estimate(runs: list[Run], writes_per_job: float, bytes_per_job: float) -> str:
    service_s = statistics.median(runs[0].service_s)
    per_worker = 1 / service_s
    average = JOBS_PER_DAY / 86_400
    peak = average * PEAK_FACTOR
    needed = math.ceil(peak / (per_worker * TARGET_UTILISATION))
    return f"""
Estimate for {JOBS_PER_DAY:,} jobs a day of this size (from the measured per-job cost):
  average {average:.2f} jobs/s; a peak hour of {PEAK_FACTOR:g}x average is {peak:.2f} jobs/s.
  one worker process plans {per_worker:.2f} jobs/s (median service time {service_s:.2f} s, one
  core each), so the peak needs {needed} worker processes at {TARGET_UTILISATION:.0%}
  utilisation ({math.ceil(needed / 2)} machines of 2 cores; the daily average alone needs
  {average / per_worker:.1f} cores). Larger jobs cost more each: measure the real mix with
  `--deliveries N` and scale the worker count by it.
  PostgreSQL: {writes_per_job:.1f} row writes and {bytes_per_job / 1024:.1f} KiB per job
  (the plan's route JSON dominates): {peak * writes_per_job:.0f} row writes/s at the peak, which
  one small server absorbs; {JOBS_PER_DAY * bytes_per_job / 2**30:.2f} GiB a day, so disk grows
  {365 * JOBS_PER_DAY * bytes_per_job / 2**40:.2f} TiB a year without a retention policy.
  Redis carries only job ids (~1 KiB per message): idle at this rate.
  What saturates first: worker CPU (planning is CPU-bound; add worker processes, one per
  core); then the database's disk, through stored routes, unless old plans are pruned; the
  connection count grows by one pool per API process and per worker (keep workers x pool under
  max_connections, or put PgBouncer in front)."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.jobs", description=__doc__)
    parser.add_argument("--jobs", type=int, default=200)
    parser.add_argument("--deliveries", type=int, default=3)
    parser.add_argument("--buildings", type=int, default=400)
    parser.add_argument(
        "--database-url",
        default=os.environ.get("PLANNER_TEST_POSTGRES_URL", DEFAULT_DATABASE_URL),
    )
    args = parser.parse_args(argv)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start")
    with redis_server() as broker, schema(args.database_url) as database:
        environment = {
            **database,
            "PLANNER_BROKER_URL": broker,
            "PLANNER_LOG_REQUESTS": "false",
            "PLANNER_PLANNING_TIME_BUDGET_S": "60",
        }
        engine = build_engine(
            Settings(
                database_url=args.database_url, database_schema=database["PLANNER_DATABASE_SCHEMA"]
            )
        )
        log = Path(tempfile.mkdtemp()) / "api.log"
        with (
            serve(environment, log_path=log) as url,
            httpx.Client(base_url=url, headers=AUTH, timeout=120) as http,
        ):
            city_id = http.post("/v1/cities", json={"name": "bench", "center": [24.9384, 60.1699]})
            city = {"city_id": city_id.json()["id"]}
            upload = http.put(
                f"/v1/cities/{city['city_id']}/buildings", json=city_document(args.buildings, 0)
            )
            assert upload.status_code == 200, upload.text
            city["vehicle_id"] = http.post("/v1/vehicles", json={}).json()["id"]
            points = crossings(args.buildings)
            runs = []
            for count in (1, 2):
                run = measure(engine, http, city, points, count, args, environment)
                runs.append(run)
                print(
                    f"{count} worker{'s' if count > 1 else ''}: {run.jobs} jobs in "
                    f"{run.makespan_s:.1f} s = {run.throughput:.2f} jobs/s; queue latency p50 "
                    f"{percentile(run.queue_latency_s, 50):.1f} s, p99 "
                    f"{percentile(run.queue_latency_s, 99):.1f} s; service time median "
                    f"{statistics.median(run.service_s):.2f} s"
                )
        ratio = runs[1].throughput / runs[0].throughput
        print(f"throughput ratio 2 workers / 1 worker: {ratio:.2f} (target >= 1.7)")
        writes, size = storage_per_job(
            engine, database["PLANNER_DATABASE_SCHEMA"], sum(r.jobs for r in runs) + 6
        )
        engine.dispose()
    print(estimate(runs, writes, size))
    print(f"load average {os.getloadavg()[0]:.1f} at the end (the machine is shared)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
