"""A job row as the API shows it (GET /v1/jobs/{id}, the 202 answer, the callback body)."""

from __future__ import annotations

import json
from datetime import datetime

from app.db.base import utcnow
from app.errors import Problem
from app.jobs.models import PlanJob
from app.jobs.schemas import FINISHED, CallbackState, JobCallbackOut, JobOut, JobStatus

MAX_RUNNING_PROGRESS = 0.99


def job_url(job_id: str) -> str:
    return f"/v1/jobs/{job_id}"


def progress(job: PlanJob, budget_s: float, now: datetime | None = None) -> float:
    status = JobStatus(job.status)
    if status in FINISHED:
        return 1.0
    if status == JobStatus.QUEUED or job.started_at is None:
        return 0.0
    elapsed_s = ((now or utcnow()) - job.started_at).total_seconds()
    return round(min(MAX_RUNNING_PROGRESS, max(0.0, elapsed_s / budget_s)), 3)


def job_out(job: PlanJob, budget_s: float) -> JobOut:
    callback = None
    if job.callback_url is not None:
        callback = JobCallbackOut(
            url=job.callback_url,
            state=CallbackState(job.callback_state) if job.callback_state else None,
            attempts=job.callback_attempts,
            delivered_at=job.callback_delivered_at,
            last_error=job.callback_last_error,
        )
    return JobOut(
        id=job.id,
        status=JobStatus(job.status),
        progress=progress(job, budget_s),
        created_at=job.created_at,
        started_at=job.started_at,
        finished_at=job.finished_at,
        attempts=job.attempts,
        city_id=job.city_id,
        deliveries=job.deliveries,
        plan_id=job.plan_id,
        plan_url=f"/v1/plans/{job.plan_id}" if job.plan_id else None,
        problem=Problem.model_validate(json.loads(job.problem_json)) if job.problem_json else None,
        callback=callback,
    )
