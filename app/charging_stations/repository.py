"""Queries of the charging stations domain."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sqlalchemy import delete, insert, select
from sqlalchemy.orm import Session

from app.charging_stations.models import ChargingStationRecord


class StationRepository:
    def __init__(self, session: Session) -> None:
        self.session = session

    def replace(self, city_id: str, rows: list[dict[str, Any]]) -> None:
        self.session.execute(
            delete(ChargingStationRecord).where(ChargingStationRecord.city_id == city_id)
        )
        if rows:
            self.session.execute(insert(ChargingStationRecord), rows)

    def page(self, city_id: str, after: int, limit: int) -> Sequence[ChargingStationRecord]:
        return self.session.scalars(
            select(ChargingStationRecord)
            .where(ChargingStationRecord.city_id == city_id, ChargingStationRecord.id > after)
            .order_by(ChargingStationRecord.id)
            .limit(limit)
        ).all()

    def all(self, city_id: str) -> Sequence[ChargingStationRecord]:
        return self.session.scalars(
            select(ChargingStationRecord)
            .where(ChargingStationRecord.city_id == city_id)
            .order_by(ChargingStationRecord.id)
        ).all()
