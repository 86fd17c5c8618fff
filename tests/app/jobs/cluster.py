"""Real processes for the queue tests: a redis-server of the test's own (a free port, no
persistence: never the machine's shared one), Celery workers, uvicorn API processes (see
tests/app/faults.py), all on one PostgreSQL schema made for the test."""

from __future__ import annotations

import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy import text

from app.db.engine import build_engine
from app.db.migrate import upgrade_to_head
from app.settings import Settings
from tests.app.faults import free_port
from tests.app.helpers import CENTER, grid_city, lonlat

ROOT = Path(__file__).resolve().parents[3]
ADMIN_KEY = "queue-test-admin-key-0123456789"
HEADERS = {"Authorization": f"Bearer {ADMIN_KEY}"}


class RedisServer:
    def __init__(self) -> None:
        binary = shutil.which("redis-server")
        if binary is None:
            if os.environ.get("CI"):
                raise AssertionError("redis-server is missing (.ci/run installs it)")
            pytest.skip("redis-server is not installed")
        self.binary = binary
        self.port = free_port()
        self.url = f"redis://127.0.0.1:{self.port}/0"
        self.process: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        self.process = subprocess.Popen(
            [
                self.binary,
                "--port",
                str(self.port),
                "--bind",
                "127.0.0.1",
                "--save",
                "",
                "--appendonly",
                "no",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + 30
        while not self._answers():
            assert time.monotonic() < deadline, "redis-server did not start"
            time.sleep(0.05)

    def _answers(self) -> bool:
        try:
            with socket.create_connection(("127.0.0.1", self.port), timeout=1) as connection:
                connection.sendall(b"PING\r\n")
                return connection.recv(16).startswith(b"+PONG")
        except OSError:
            return False

    def kill(self) -> None:
        """SIGKILL: the broker is gone, and with it every message it held (no persistence)."""
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=30)


class Worker:
    """`celery -A app.worker worker -c 1` in a process group of its own, so SIGKILL takes its
    pool child with it (a machine lost, not a tidy shutdown)."""

    def __init__(self, environment: dict[str, str], name: str) -> None:
        self.environment = {**os.environ, **environment}
        self.name = name
        self.process: subprocess.Popen[bytes] | None = None
        self.log = tempfile.NamedTemporaryFile(prefix=f"worker-{name}-", suffix=".log")  # noqa: SIM115 (lives as long as the worker)

    def log_tail(self, characters: int = 4000) -> str:
        """The end of the worker's stderr, for a failing assertion's message."""
        return Path(self.log.name).read_text(errors="replace")[-characters:]

    def start(self) -> None:
        self.process = subprocess.Popen(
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
                f"{self.name}@%h",
                "--loglevel",
                "WARNING",
                "--without-gossip",
                "--without-mingle",
                "--without-heartbeat",
            ],
            cwd=ROOT,
            env=self.environment,
            stdout=subprocess.DEVNULL,
            stderr=self.log,
            start_new_session=True,
        )

    def kill(self) -> None:
        assert self.process is not None
        os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=30)

    def stop(self) -> None:
        if self.process is None or self.process.poll() is not None:
            return
        os.killpg(self.process.pid, signal.SIGTERM)
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.kill()


@contextmanager
def postgres_schema() -> Iterator[dict[str, str]]:
    """A migrated schema of its own: the PLANNER_* variables that point at it."""
    url = os.environ.get("PLANNER_TEST_POSTGRES_URL")
    if not url:
        pytest.skip("PLANNER_TEST_POSTGRES_URL is not set")
    schema = f"queue_{os.getpid()}_{random.randrange(1 << 30)}"
    admin = build_engine(Settings(database_url=url))
    with admin.begin() as connection:
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    engine = build_engine(Settings(database_url=url, database_schema=schema))
    upgrade_to_head(engine)
    engine.dispose()
    try:
        yield {"PLANNER_DATABASE_URL": url, "PLANNER_DATABASE_SCHEMA": schema}
    finally:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        admin.dispose()


def environment(database: dict[str, str], broker_url: str, **extra: str) -> dict[str, str]:
    return {
        **database,
        "PLANNER_BROKER_URL": broker_url,
        "PLANNER_ADMIN_API_KEY": ADMIN_KEY,
        "PLANNER_LOG_REQUESTS": "false",
        "PLANNER_MIGRATE_ON_STARTUP": "false",
        "PLANNER_PLANNING_TIME_BUDGET_S": "60",
        "PLANNER_JOB_LEASE_S": "3",
        "PLANNER_JOB_SWEEP_INTERVAL_S": "0.5",
        "PLANNER_JOB_REDISPATCH_S": "2",
        "PLANNER_CALLBACK_ALLOWED_NETWORKS": '["127.0.0.0/8"]',
        "PLANNER_CALLBACK_BACKOFF_S": "0.2",
        **extra,
    }


def street_city(http: httpx.Client, blocks: int = 8) -> dict[str, Any]:
    """A city of `blocks` x `blocks` 30 m blocks 100 m apart and a vehicle; `job(n, seed)` is
    a plan body with `n` deliveries on the streets between them (all reachable)."""
    city_id = http.post("/v1/cities", json={"name": "grid", "center": list(CENTER)}).json()["id"]
    upload = http.put(f"/v1/cities/{city_id}/buildings", json=grid_city(blocks, spacing_m=100.0))
    assert upload.status_code == 200, upload.text
    vehicle_id = http.post("/v1/vehicles", json={}).json()["id"]
    return {"city_id": city_id, "vehicle_id": vehicle_id, "blocks": blocks}


def job_body(city: dict[str, Any], deliveries: int, seed: int) -> dict[str, Any]:
    rng = random.Random(seed)
    half = 50.0 * (city["blocks"] - 1)
    streets = [-half + 50.0 + 100.0 * i for i in range(city["blocks"] - 1)]
    points = [(rng.choice(streets), rng.uniform(-half, half)) for _ in range(deliveries)]
    return {
        "city_id": city["city_id"],
        "vehicle_id": city["vehicle_id"],
        "depot": lonlat(-half - 50.0, -half - 50.0),
        "deliveries": [
            {"id": f"d{n}", "location": lonlat(x, y), "payload_kg": 0.5}
            for n, (x, y) in enumerate(points)
        ],
        "options": {"seed": seed},
    }


def wait_job(
    http: httpx.Client, job_id: str, statuses: tuple[str, ...], timeout_s: float = 120
) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while True:
        job: dict[str, Any] = http.get(f"/v1/jobs/{job_id}").json()
        if job["status"] in statuses:
            return job
        assert time.monotonic() < deadline, f"job {job_id} still {job['status']}"
        time.sleep(0.05)
