"""The Celery worker: `celery -A app.worker worker` (needs PLANNER_BROKER_URL, and the same
PLANNER_DATABASE_URL as the API processes). Acks late, prefetch 1, one job per process at a
time (`-c N` for N processes), soft and hard time limits from the planning budget, messages
put back when a process dies (app/jobs/queue.py). Each worker process builds its own resources
after the fork: its own engine and its own obstacle-index cache, filled lazily per city
version from the database."""

from __future__ import annotations

from typing import Any

from celery.signals import worker_process_init, worker_process_shutdown

import app.db.models  # noqa: F401  (every table, so the ORM can resolve foreign keys)
from app.jobs.dispatch import CeleryDispatcher
from app.jobs.queue import RUN_JOB_TASK, build_celery
from app.jobs.runner import run_job
from app.ops.metrics import Metrics
from app.resources import Resources, build_resources
from app.settings import Settings

settings = Settings()
if not settings.broker_url:
    raise SystemExit("PLANNER_BROKER_URL is not set: without a broker, jobs run inside the API")

celery_app = build_celery(settings)
_state: dict[str, Resources] = {}


def _resources() -> Resources:
    if "resources" not in _state:
        _state["resources"] = build_resources(settings, Metrics())
    return _state["resources"]


def _after_fork(**_: Any) -> None:
    _state.clear()  # never share the parent's engine (its connections) with a child


def _before_exit(**_: Any) -> None:
    resources = _state.pop("resources", None)
    if resources is not None:
        resources.engine.dispose()


def run_plan_job(job_id: str) -> None:
    """Claim and run the job; a message for a job already claimed, finished or cancelled is
    a no-op (the broker may deliver one more than once)."""
    run_job(_resources(), CeleryDispatcher(celery_app), job_id)


worker_process_init.connect(_after_fork, weak=False)
worker_process_shutdown.connect(_before_exit, weak=False)
celery_app.task(name=RUN_JOB_TASK)(run_plan_job)
