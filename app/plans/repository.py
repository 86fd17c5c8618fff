"""Queries of the plans domain."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.plans.models import PlanRecord


class PlanRepository:
    def __init__(self, session: Session) -> None:
        self.session = session

    def add(self, plan: PlanRecord) -> PlanRecord:
        self.session.add(plan)
        self.session.flush()
        return plan

    def get(self, plan_id: str, tenant_id: str) -> PlanRecord | None:
        """The tenant's plan; another tenant's is None, exactly like a missing one."""
        record = self.session.get(PlanRecord, plan_id)
        return record if record is not None and record.tenant_id == tenant_id else None
