"""Running one job, the same in a Celery worker and in the in-process pool.

1. Claim the row (queued, or running with an expired lease) with a conditional update: the
   attempt number is ours. Nothing else runs it while we renew the lease (a heartbeat every
   third of PLANNER_JOB_LEASE_S).
2. Plan with `PlanService.compute`, the synchronous path's own computation; its budget starts
   here, when a worker picks the job up, not at submission.
3. Store the outcome in one transaction with the status change, conditioned on our attempt
   still holding the job: a cancelled or taken-over job discards the result; the plan table's
   unique job_id is the last guard against a second plan.
4. Deliver the callback (retries with backoff come from the sweeper).

Transient failures (503s: planner_busy, city_index_building, database_unavailable) and crashes
put the job back in the queue, up to PLANNER_JOB_MAX_ATTEMPTS claims; client errors (4xx) fail
it with the problem the synchronous answer would have had.
"""

from __future__ import annotations

import logging
import threading
import time
from types import TracebackType
from typing import TYPE_CHECKING

from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.db.base import new_id
from app.errors import JobAttemptsExhausted, PlanningTimeout, ProblemError
from app.jobs.callbacks import deliver_callback
from app.jobs.repository import JobRepository
from app.jobs.schemas import JobStatus
from app.plans.models import PlanRecord
from app.plans.schemas import PlanRequest
from app.plans.service import PlanService
from app.resources import Resources

if TYPE_CHECKING:
    from app.jobs.dispatch import Dispatcher

logger = logging.getLogger(__name__)

MAX_RETRY_DELAY_S = 60.0


class Heartbeat:
    """Renews the lease of (job, attempt) in a thread of its own while the planner runs."""

    def __init__(self, resources: Resources, job_id: str, attempt: int) -> None:
        self.resources = resources
        self.job_id = job_id
        self.attempt = attempt
        self.lost = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, name=f"lease-{job_id}", daemon=True)

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(
        self,
        _type: type[BaseException] | None,
        _value: BaseException | None,
        _traceback: TracebackType | None,
    ) -> None:
        self._stop.set()
        self._thread.join()

    def _beat(self) -> None:
        lease_s = self.resources.settings.job_lease_s
        while not self._stop.wait(lease_s / 3):
            try:
                with self.resources.sessionmaker() as session:
                    if not JobRepository(session).renew(self.job_id, self.attempt, lease_s):
                        self.lost.set()  # cancelled or taken over: the result will be dropped
                        return
            except Exception as exc:  # the database is away: try again next beat
                logger.warning("lease of job %s not renewed: %s", self.job_id, exc)


def run_job(resources: Resources, dispatcher: Dispatcher, job_id: str) -> JobStatus | None:
    """Run the job if it is ours to run; its status afterwards, None when it was not."""
    settings = resources.settings
    with resources.sessionmaker() as session:
        jobs = JobRepository(session)
        attempt = jobs.claim(job_id, settings.job_lease_s)
        if attempt is None:
            return None
        job = jobs.get(job_id)
        assert job is not None
        tenant_id, request_json = job.tenant_id, job.request_json
        if attempt > settings.job_max_attempts:
            status = _fail(
                session,
                job_id,
                attempt,
                JobAttemptsExhausted(f"claimed {attempt - 1} times without finishing"),
            )
        else:
            with Heartbeat(resources, job_id, attempt):
                status = _plan(
                    session, resources, dispatcher, job_id, attempt, tenant_id, request_json
                )
    if status in (JobStatus.SUCCEEDED, JobStatus.FAILED):
        deliver_callback(resources, job_id)
    return status


def _plan(
    session: Session,
    resources: Resources,
    dispatcher: Dispatcher,
    job_id: str,
    attempt: int,
    tenant_id: str,
    request_json: str,
) -> JobStatus | None:
    try:
        request = PlanRequest.model_validate_json(request_json)
        # The budget starts now, when a worker has taken the job, not at its submission.
        record, _ = PlanService(session, resources, tenant_id, time.monotonic()).compute(request)
    except ProblemError as error:
        session.rollback()
        if error.status >= 500 and attempt < resources.settings.job_max_attempts:
            return _requeue(session, dispatcher, job_id, attempt, _retry_delay_s(error, attempt))
        return _fail(session, job_id, attempt, error)
    except SoftTimeLimitExceeded:
        session.rollback()
        return _fail(session, job_id, attempt, PlanningTimeout("the job ran past its time limit"))
    except Exception:
        logger.exception("job %s attempt %d crashed", job_id, attempt)
        session.rollback()
        if attempt < resources.settings.job_max_attempts:
            return _requeue(session, dispatcher, job_id, attempt, 2.0**attempt)
        return _fail(session, job_id, attempt, ProblemError("the planner crashed"))
    return _succeed(session, job_id, attempt, record)


def _retry_delay_s(error: ProblemError, attempt: int) -> float:
    retry_after = (error.headers or {}).get("Retry-After")
    if retry_after is not None and retry_after.isdigit():
        return float(retry_after)
    return min(MAX_RETRY_DELAY_S, 2.0**attempt)


def _requeue(
    session: Session, dispatcher: Dispatcher, job_id: str, attempt: int, delay_s: float
) -> JobStatus | None:
    if not JobRepository(session).requeue(job_id, attempt, delay_s):
        return None
    try:
        dispatcher.dispatch(job_id, delay_s)
    except ProblemError:  # broker away: the sweeper publishes it again later
        logger.warning("job %s requeued but not published", job_id)
    return JobStatus.QUEUED


def _fail(session: Session, job_id: str, attempt: int, error: ProblemError) -> JobStatus | None:
    problem = error.problem().model_dump_json(exclude_none=True)
    if not JobRepository(session).finish(job_id, attempt, JobStatus.FAILED, problem_json=problem):
        session.rollback()
        return None
    session.commit()
    return JobStatus.FAILED


def _succeed(session: Session, job_id: str, attempt: int, record: PlanRecord) -> JobStatus | None:
    record.id = new_id()
    record.job_id = job_id
    jobs = JobRepository(session)
    try:
        if not jobs.finish(job_id, attempt, JobStatus.SUCCEEDED, plan_id=record.id):
            session.rollback()
            logger.info("job %s attempt %d: cancelled or taken over, plan dropped", job_id, attempt)
            return None
        session.add(record)
        session.commit()
    except IntegrityError:  # a plan for this job exists already, or its city is gone
        session.rollback()
        return None
    return JobStatus.SUCCEEDED
