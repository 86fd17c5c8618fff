"""Bodies of the job endpoints, of the callback and of the callback secret."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from app.common.pagination import PageMeta
from app.errors import Problem
from app.jobs.examples import CALLBACK_SECRET, JOB, JOB_PAGE


class JobStatus(StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"


FINISHED = frozenset({JobStatus.SUCCEEDED, JobStatus.FAILED, JobStatus.CANCELLED})


class CallbackState(StrEnum):
    PENDING = "pending"
    DELIVERED = "delivered"
    FAILED = "failed"


class JobCallbackOut(BaseModel):
    url: str
    state: CallbackState | None = Field(
        description="None until the job finishes; `pending` while deliveries are tried, "
        "`delivered` after a 2xx, `failed` after PLANNER_CALLBACK_MAX_ATTEMPTS."
    )
    attempts: int
    delivered_at: datetime | None
    last_error: str | None = Field(description="Why the last delivery failed, e.g. `http_500`.")


class JobOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [JOB]})

    id: str
    status: JobStatus = Field(
        description="queued -> running -> succeeded | failed; cancelled from queued or running. "
        "A running job whose worker is lost goes back to running under another worker."
    )
    progress: float = Field(
        ge=0,
        le=1,
        description="0 while queued; while running, the share of the planning budget used (an "
        "upper-bound estimate: a plan never runs past its budget), at most 0.99; 1 once finished.",
    )
    created_at: datetime
    started_at: datetime | None = Field(description="When the current (or last) attempt began.")
    finished_at: datetime | None
    attempts: int = Field(description="Times a worker claimed the job.")
    city_id: str
    deliveries: int
    plan_id: str | None = Field(description="On success: the stored plan.")
    plan_url: str | None = Field(description="On success: `/v1/plans/{plan_id}`.")
    problem: Problem | None = Field(
        description="On failure: the problem the synchronous request would have answered "
        "(same `code`), or `job_attempts_exhausted`."
    )
    callback: JobCallbackOut | None


class JobPage(PageMeta):
    model_config = ConfigDict(json_schema_extra={"examples": [JOB_PAGE]})

    items: list[JobOut]


class JobEvent(BaseModel):
    """The body POSTed to `callback_url` once the job has succeeded or failed (Standard
    Webhooks layout: type, timestamp, data)."""

    type: Literal["plan_job.succeeded", "plan_job.failed"]
    timestamp: datetime
    data: JobOut


class CallbackSecretOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [CALLBACK_SECRET]})

    secret: str = Field(
        description="`whsec_` + base64 of 32 random bytes; the HMAC-SHA256 key is the base64 "
        "decoded part. Verify `webhook-signature` (`v1,<base64 HMAC of "
        "'{webhook-id}.{webhook-timestamp}.{body}'>`, space-separated when two secrets sign) "
        "and refuse a `webhook-timestamp` more than 5 minutes from your clock."
    )
    created_at: datetime
    previous_valid_until: datetime | None = Field(
        description="After a rotation: until when the previous secret signs too."
    )
