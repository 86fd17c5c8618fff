"""Vehicle profiles: stored once, referenced by id from paths and plans (or given inline)."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.common.pagination import PageParams
from app.errors import ErrorItem, InvalidVehicle, VehicleNotFound
from app.vehicles.models import VehicleRecord
from app.vehicles.repository import VehicleRepository
from app.vehicles.schemas import VehicleCreate, VehicleOut, VehiclePage, VehicleProfile
from core import Vehicle

PROFILE_FIELDS = tuple(VehicleProfile.model_fields)


def core_vehicle(profile: VehicleProfile) -> Vehicle:
    """The core's vehicle; its own cross-field checks become `invalid_vehicle`."""
    try:
        return profile.to_core()
    except ValueError as exc:
        raise InvalidVehicle(
            str(exc), [ErrorItem(reason="invalid_vehicle", message=str(exc))]
        ) from exc


def vehicle_out(record: VehicleRecord) -> VehicleOut:
    return VehicleOut.model_validate(record, from_attributes=True)


class VehicleService:
    def __init__(self, session: Session, tenant_id: str) -> None:
        self.session = session
        self.tenant_id = tenant_id
        self.vehicles = VehicleRepository(session)

    def create(self, body: VehicleCreate, vehicle_id: str | None = None) -> VehicleOut:
        core_vehicle(body)
        record = VehicleRecord(
            name=body.name,
            tenant_id=self.tenant_id,
            **body.model_dump(include=set(PROFILE_FIELDS)),
        )
        if vehicle_id is not None:
            record.id = vehicle_id
        self.vehicles.add(record)
        self.session.commit()
        return vehicle_out(record)

    def get(self, vehicle_id: str) -> VehicleOut:
        record = self.vehicles.get(vehicle_id, self.tenant_id)
        if record is None:
            raise VehicleNotFound(f"no vehicle with id {vehicle_id!r}")
        return vehicle_out(record)

    def page(self, page: PageParams) -> VehiclePage:
        records = self.vehicles.page(self.tenant_id, page.cursor, page.limit + 1)
        items = [vehicle_out(record) for record in records[: page.limit]]
        next_cursor = items[-1].id if len(records) > page.limit else None
        return VehiclePage(items=items, next_cursor=next_cursor)

    def resolve(self, vehicle_id: str | None, inline: VehicleProfile | None) -> Vehicle:
        """The core vehicle of a path or plan request: a stored one or the inline profile."""
        if inline is not None:
            return core_vehicle(inline)
        assert vehicle_id is not None
        return core_vehicle(
            VehicleProfile.model_validate(
                self.get(vehicle_id).model_dump(include=set(PROFILE_FIELDS))
            )
        )
