"""Queries of the vehicles domain."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.vehicles.models import VehicleRecord


class VehicleRepository:
    def __init__(self, session: Session) -> None:
        self.session = session

    def add(self, vehicle: VehicleRecord) -> VehicleRecord:
        self.session.add(vehicle)
        self.session.flush()
        return vehicle

    def get(self, vehicle_id: str, tenant_id: str) -> VehicleRecord | None:
        """The tenant's vehicle; another tenant's is None, exactly like a missing one."""
        record = self.session.get(VehicleRecord, vehicle_id)
        return record if record is not None and record.tenant_id == tenant_id else None

    def page(self, tenant_id: str, after_id: str | None, limit: int) -> Sequence[VehicleRecord]:
        query = (
            select(VehicleRecord)
            .where(VehicleRecord.tenant_id == tenant_id)
            .order_by(VehicleRecord.id)
            .limit(limit)
        )
        if after_id is not None:
            query = query.where(VehicleRecord.id > after_id)
        return self.session.scalars(query).all()
