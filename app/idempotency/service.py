"""The idempotency record of one (tenant, key): claimed before planning, completed in the
same transaction as the plan it produced, replayed for every retry.

- First request: a row `in_progress` is inserted and committed (the unique constraint on
  (tenant, key) makes the claim atomic on both databases), then the plan is made.
- Retry with the same body while it runs: 409 `idempotency_request_in_progress`.
- Retry after it finished: the stored answer, same status: a 201 re-reads the plan; a 4xx
  problem is stored as answered. 5xx and 503 answers are not stored (the row is released),
  so a retry after an outage plans again.
- Same key, other body (SHA-256 of the canonical JSON of the validated request): 422
  `idempotency_key_reused`.
- A claim left `in_progress` by a process that died is taken over once it is older than
  `stale_after_s` (more than any request can run); an expired row is reused as new.
"""

from __future__ import annotations

import hashlib
import json
import re
import time
from dataclasses import dataclass
from datetime import timedelta
from typing import Any

from pydantic import BaseModel
from sqlalchemy import delete, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.db.base import utcnow
from app.errors import (
    IdempotencyInProgress,
    IdempotencyKeyReused,
    InvalidIdempotencyKey,
    ProblemError,
)
from app.idempotency.models import IdempotencyRecord

PURGE_INTERVAL_S = 3600.0


def fingerprint(body: BaseModel) -> str:
    """SHA-256 of the request's canonical JSON (sorted keys, no whitespace), taken after
    validation, so key order and spacing do not matter but every value does."""
    canonical = json.dumps(
        body.model_dump(mode="json"), sort_keys=True, separators=(",", ":"), ensure_ascii=False
    )
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


MAX_KEY_LENGTH = 255
"""Characters of a key (the column's width; more failed on PostgreSQL with a 500)."""
PRINTABLE_ASCII = re.compile(r"[ -~]*[!-~][ -~]*")


def normalise_key(raw: str) -> str:
    """The key as an RFC 8941 sf-string (`"abc"`) or, leniently, bare (`abc`): 1-255 printable
    ASCII characters, not all spaces. Anything else, the empty key `""` included, is 422
    `invalid_idempotency_key` (an empty key used to be ignored: the client thought it was
    protected from double submission and was not)."""
    key = raw.strip()
    if len(key) >= 2 and key[0] == key[-1] == '"':
        key = key[1:-1]
    if len(key) > MAX_KEY_LENGTH or not PRINTABLE_ASCII.fullmatch(key):
        raise InvalidIdempotencyKey(
            f"Idempotency-Key must be 1 to {MAX_KEY_LENGTH} printable ASCII characters "
            "(quoted or bare), not all spaces"
        )
    return key


@dataclass(frozen=True)
class Stored:
    """A finished answer to replay: a plan (201), a problem (4xx) or an asynchronous job (202)."""

    status: int
    plan_id: str | None
    problem: dict[str, Any] | None
    job_id: str | None = None


class IdempotencyStore:
    def __init__(self, session: Session, tenant_id: str, ttl_s: int, stale_after_s: float):
        self.session = session
        self.tenant_id = tenant_id
        self.ttl_s = ttl_s
        self.stale_after_s = stale_after_s

    def claim(self, key: str, digest: str) -> int | Stored:
        """The id of a fresh claim on `key` (committed), or the stored answer to replay."""
        now = utcnow()
        record = IdempotencyRecord(
            tenant_id=self.tenant_id,
            key=key,
            fingerprint=digest,
            state="in_progress",
            created_at=now,
            locked_at=now,
            expires_at=now + timedelta(seconds=self.ttl_s),
        )
        self.session.add(record)
        try:
            self.session.commit()
            return record.id
        except IntegrityError:
            self.session.rollback()
        existing = self.session.scalar(
            select(IdempotencyRecord).where(
                IdempotencyRecord.tenant_id == self.tenant_id, IdempotencyRecord.key == key
            )
        )
        if existing is None:  # deleted by a purge meanwhile: claim again
            return self.claim(key, digest)
        if existing.expires_at <= now:
            return self._take_over(existing, digest, expired=True)
        if existing.fingerprint != digest:
            self.session.rollback()
            raise IdempotencyKeyReused(
                "this Idempotency-Key was first used with another request body; use a new key"
            )
        if existing.state == "in_progress":
            if (now - existing.locked_at).total_seconds() > self.stale_after_s:
                return self._take_over(existing, digest, expired=False)
            self.session.rollback()
            raise IdempotencyInProgress(
                "the first request with this key is still being planned; retry shortly",
                headers={"Retry-After": "1"},
            )
        stored = Stored(
            status=existing.response_status or 201,
            plan_id=existing.plan_id,
            problem=json.loads(existing.response_json) if existing.response_json else None,
            job_id=existing.job_id,
        )
        self.session.rollback()
        return stored

    def _take_over(self, existing: IdempotencyRecord, digest: str, expired: bool) -> int | Stored:
        """Reclaim an expired or abandoned row; the conditional update makes exactly one of
        several concurrent retries win, the others see `in_progress`."""
        now = utcnow()
        taken = self.session.execute(
            update(IdempotencyRecord)
            .where(
                IdempotencyRecord.id == existing.id,
                IdempotencyRecord.locked_at == existing.locked_at,
            )
            .values(
                fingerprint=digest,
                state="in_progress",
                response_status=None,
                response_json=None,
                plan_id=None,
                job_id=None,
                locked_at=now,
                expires_at=(now + timedelta(seconds=self.ttl_s))
                if expired
                else existing.expires_at,
            )
        )
        self.session.commit()
        if getattr(taken, "rowcount", 0) == 1:
            return existing.id
        raise IdempotencyInProgress(
            "another retry with this key has just started; retry shortly",
            headers={"Retry-After": "1"},
        )

    def complete(self, record_id: int, plan_id: str) -> None:
        """Mark the claim done with its plan, in the caller's transaction (the plan's)."""
        self.session.execute(
            update(IdempotencyRecord)
            .where(IdempotencyRecord.id == record_id)
            .values(state="done", response_status=201, plan_id=plan_id)
        )

    def complete_job(self, record_id: int, job_id: str) -> None:
        """Mark the claim answered by an asynchronous job (202), in the job's transaction."""
        self.session.execute(
            update(IdempotencyRecord)
            .where(IdempotencyRecord.id == record_id)
            .values(state="done", response_status=202, job_id=job_id)
        )

    def fail(self, record_id: int, error: ProblemError) -> None:
        """Store a 4xx answer for replay; release the claim for anything transient."""
        self.session.rollback()
        if error.status >= 500 or error.status == 409:
            self.release(record_id)
            return
        self.session.execute(
            update(IdempotencyRecord)
            .where(IdempotencyRecord.id == record_id)
            .values(
                state="done",
                response_status=error.status,
                response_json=error.problem().model_dump_json(exclude_none=True),
            )
        )
        self.session.commit()

    def release(self, record_id: int) -> None:
        self.session.rollback()
        self.session.execute(delete(IdempotencyRecord).where(IdempotencyRecord.id == record_id))
        self.session.commit()


def purge_expired(session: Session) -> int:
    """Delete expired keys (at startup and at most hourly while serving)."""
    result = session.execute(
        delete(IdempotencyRecord).where(IdempotencyRecord.expires_at <= utcnow())
    )
    session.commit()
    return int(getattr(result, "rowcount", 0) or 0)


class PurgeClock:
    """When the expired keys were last purged by this process."""

    def __init__(self) -> None:
        self.last = time.monotonic()

    def due(self) -> bool:
        if time.monotonic() - self.last < PURGE_INTERVAL_S:
            return False
        self.last = time.monotonic()
        return True
