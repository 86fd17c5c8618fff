"""Queries of the restrictions domain."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sqlalchemy import delete, insert, select
from sqlalchemy.orm import Session

from app.restrictions.models import RestrictionRecord, RestrictionSet


class RestrictionRepository:
    def __init__(self, session: Session) -> None:
        self.session = session

    def set_of(self, city_id: str) -> RestrictionSet | None:
        return self.session.get(RestrictionSet, city_id)

    def version(self, city_id: str) -> int:
        found = self.set_of(city_id)
        return found.version if found is not None else 0

    def replace_set(self, city_id: str, version: int, rows: list[dict[str, Any]]) -> None:
        """The uploaded set becomes `rows` at `version` (temporary volumes stay)."""
        self.session.execute(
            delete(RestrictionRecord).where(
                RestrictionRecord.city_id == city_id, RestrictionRecord.set_version.is_not(None)
            )
        )
        if rows:
            self.session.execute(insert(RestrictionRecord), rows)
        found = self.set_of(city_id)
        if found is None:
            self.session.add(RestrictionSet(city_id=city_id, version=version, count=len(rows)))
        else:
            found.version, found.count = version, len(rows)

    def add(self, record: RestrictionRecord) -> RestrictionRecord:
        self.session.add(record)
        self.session.flush()
        return record

    def all(self, city_id: str) -> Sequence[RestrictionRecord]:
        """Every restriction of the city: the uploaded set in upload order, then the temporary
        ones oldest first."""
        return self.session.scalars(
            select(RestrictionRecord)
            .where(RestrictionRecord.city_id == city_id)
            .order_by(
                RestrictionRecord.set_version.is_(None),
                RestrictionRecord.feature_index,
                RestrictionRecord.id,
            )
        ).all()

    def get(self, city_id: str, restriction_id: str) -> RestrictionRecord | None:
        return self.session.scalars(
            select(RestrictionRecord).where(
                RestrictionRecord.city_id == city_id,
                RestrictionRecord.restriction_id == restriction_id,
            )
        ).first()

    def temporary_ids(self, city_id: str) -> set[str]:
        return set(
            self.session.scalars(
                select(RestrictionRecord.restriction_id).where(
                    RestrictionRecord.city_id == city_id, RestrictionRecord.set_version.is_(None)
                )
            )
        )

    def delete(self, record: RestrictionRecord) -> None:
        self.session.delete(record)
