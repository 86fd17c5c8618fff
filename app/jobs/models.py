"""The job table: one row per asynchronous plan, the source of truth for its state. Workers
claim a row with a conditional update (status and attempt in the condition), renew the claim
(the lease) while they plan, and store the plan in the same transaction as the final status
change, so a job is planned to completion once whatever the broker redelivers. The callback's
delivery state lives on the same row. The per-tenant callback secrets have a table of their own.
"""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import ForeignKey, Index, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.db.base import ID_LENGTH, Base, CreatedAtMixin, UTCDateTime, new_id

MAX_CALLBACK_URL_LENGTH = 2048


class PlanJob(CreatedAtMixin, Base):
    __tablename__ = "plan_jobs"
    __table_args__ = (
        Index("ix_plan_jobs_status_dispatched_at", "status", "dispatched_at"),
        Index("ix_plan_jobs_callback_state_callback_next_at", "callback_state", "callback_next_at"),
    )

    id: Mapped[str] = mapped_column(String(ID_LENGTH), primary_key=True, default=new_id)
    tenant_id: Mapped[str] = mapped_column(
        String(ID_LENGTH), ForeignKey("tenants.id", ondelete="CASCADE"), index=True
    )
    city_id: Mapped[str] = mapped_column(
        String(ID_LENGTH), ForeignKey("cities.id", ondelete="CASCADE"), index=True
    )
    status: Mapped[str] = mapped_column(String(16))
    request_json: Mapped[str] = mapped_column(Text)
    deliveries: Mapped[int] = mapped_column(Integer)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    dispatches: Mapped[int] = mapped_column(Integer, default=1)
    dispatched_at: Mapped[datetime] = mapped_column(UTCDateTime())
    lease_expires_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    plan_id: Mapped[str | None] = mapped_column(String(ID_LENGTH))
    problem_json: Mapped[str | None] = mapped_column(Text)
    callback_url: Mapped[str | None] = mapped_column(String(MAX_CALLBACK_URL_LENGTH))
    callback_state: Mapped[str | None] = mapped_column(String(16))
    callback_attempts: Mapped[int] = mapped_column(Integer, default=0)
    callback_next_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    callback_lease_expires_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    callback_delivered_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    callback_last_error: Mapped[str | None] = mapped_column(String(200))


class CallbackSecret(Base):
    """A tenant's signing secret; the previous one keeps signing until `previous_valid_until`,
    so a receiver can roll over without missing a callback."""

    __tablename__ = "callback_secrets"

    tenant_id: Mapped[str] = mapped_column(
        String(ID_LENGTH), ForeignKey("tenants.id", ondelete="CASCADE"), primary_key=True
    )
    secret: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())
    previous_secret: Mapped[str | None] = mapped_column(String(64))
    previous_valid_until: Mapped[datetime | None] = mapped_column(UTCDateTime())
