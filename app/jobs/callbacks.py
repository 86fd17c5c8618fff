"""Callbacks: the tenant's signing secret, and the delivery of a finished job's result.

A delivery is claimed on the job row first (a conditional update that takes a lease and counts
the attempt), sent, then recorded (delivered, or the next attempt's time with exponential
backoff, or given up after PLANNER_CALLBACK_MAX_ATTEMPTS). The claim and the record are two
short transactions rather than one held open across the HTTP call: no row lock or pooled
connection waits on a receiver's network, and two processes still never deliver the same
callback at once, nor again after a 2xx. One case repeats a delivery: the sender dies after
the receiver's 2xx and before the record; the repeat carries the same `webhook-id`, which is
what receivers deduplicate on."""

from __future__ import annotations

import logging
from datetime import timedelta
from urllib.parse import urlsplit

import httpx
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.db.base import utcnow
from app.errors import CallbackUrlNotAllowed
from app.jobs.addresses import check_callback_url
from app.jobs.documents import job_out
from app.jobs.models import CallbackSecret, PlanJob
from app.jobs.repository import JobRepository
from app.jobs.schemas import CallbackState, JobEvent, JobStatus
from app.jobs.signing import new_secret, signed_headers
from app.resources import Resources
from app.settings import Settings

logger = logging.getLogger(__name__)

MAX_BACKOFF_S = 3600.0
LEASE_MARGIN_S = 30.0


class CallbackSecrets:
    """A tenant's secret, made on first use; rotation keeps the previous one signing for
    PLANNER_CALLBACK_SECRET_GRACE_S."""

    def __init__(self, session: Session, settings: Settings) -> None:
        self.session = session
        self.settings = settings

    def current(self, tenant_id: str) -> CallbackSecret:
        record = self.session.get(CallbackSecret, tenant_id)
        if record is not None:
            return record
        record = CallbackSecret(tenant_id=tenant_id, secret=new_secret(), created_at=utcnow())
        self.session.add(record)
        try:
            self.session.commit()
        except IntegrityError:  # made by a concurrent request: use that one
            self.session.rollback()
            existing = self.session.get(CallbackSecret, tenant_id)
            assert existing is not None
            return existing
        return record

    def rotate(self, tenant_id: str) -> CallbackSecret:
        record = self.current(tenant_id)
        now = utcnow()
        record.previous_secret = record.secret
        record.previous_valid_until = now + timedelta(seconds=self.settings.callback_secret_grace_s)
        record.secret = new_secret()
        record.created_at = now
        self.session.commit()
        return record

    def signing(self, tenant_id: str) -> list[str]:
        record = self.current(tenant_id)
        keys = [record.secret]
        valid_until = record.previous_valid_until
        if record.previous_secret and valid_until is not None and valid_until > utcnow():
            keys.append(record.previous_secret)
        return keys


def event_body(job: PlanJob, settings: Settings) -> bytes:
    succeeded = job.status == JobStatus.SUCCEEDED
    event = JobEvent(
        type="plan_job.succeeded" if succeeded else "plan_job.failed",
        timestamp=utcnow(),
        data=job_out(job, settings.planning_time_budget_s),
    )
    return event.model_dump_json().encode("utf-8")


def send(url: str, body: bytes, headers: dict[str, str], settings: Settings) -> str | None:
    """POST the callback to the address checked just now; None on a 2xx, else why not.
    Redirects are not followed (one could point anywhere)."""
    try:
        target = check_callback_url(url, settings)
    except CallbackUrlNotAllowed:
        return "not_allowed"
    netloc = urlsplit(url).netloc
    connect_to = httpx.URL(url).copy_with(host=target.address)
    extensions = {"sni_hostname": target.host} if target.scheme == "https" else {}
    request_headers = {
        "Host": netloc,
        "Content-Type": "application/json",
        "User-Agent": "uav-route-planner-callbacks",
        **headers,
    }
    try:
        with httpx.Client(
            timeout=settings.callback_timeout_s, follow_redirects=False, trust_env=False
        ) as client:
            response = client.post(
                connect_to, content=body, headers=request_headers, extensions=extensions
            )
    except httpx.HTTPError as exc:
        return type(exc).__name__
    return None if 200 <= response.status_code < 300 else f"http_{response.status_code}"


def deliver_callback(resources: Resources, job_id: str) -> CallbackState | None:
    """Try the job's callback if it is due and nobody else is delivering it; the state it
    is left in, or None when there was nothing to do."""
    settings = resources.settings
    with resources.sessionmaker() as session:
        jobs = JobRepository(session)
        attempt = jobs.claim_callback(job_id, settings.callback_timeout_s + LEASE_MARGIN_S)
        if attempt is None:
            return None
        job = jobs.get(job_id)
        if job is None or job.callback_url is None:
            return None
        url, body = job.callback_url, event_body(job, settings)
        keys = CallbackSecrets(session, settings).signing(job.tenant_id)
        session.rollback()
        error = send(url, body, signed_headers(keys, job_id, body), settings)
        if error is None:
            state, next_at = CallbackState.DELIVERED, None
        elif attempt >= settings.callback_max_attempts:
            state, next_at = CallbackState.FAILED, None
        else:
            state = CallbackState.PENDING
            backoff_s = min(MAX_BACKOFF_S, settings.callback_backoff_s * 2 ** (attempt - 1))
            next_at = utcnow() + timedelta(seconds=backoff_s)
        if error is not None:
            logger.info("callback of job %s failed (attempt %d): %s", job_id, attempt, error)
        jobs.callback_done(job_id, attempt, state, next_at, error)
        return state
