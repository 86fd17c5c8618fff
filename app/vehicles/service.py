"""Vehicle profiles: stored once, referenced by id from paths and plans (or given inline)."""

from __future__ import annotations

from pydantic import ValidationError
from sqlalchemy.orm import Session

from app.common.pagination import PageParams
from app.errors import ErrorItem, InvalidVehicle, VehicleNotFound
from app.vehicles.models import VehicleRecord
from app.vehicles.repository import VehicleRepository
from app.vehicles.schemas import VehicleCreate, VehicleOut, VehiclePage, VehicleProfile
from core import OutOfRangeError, Vehicle

PROFILE_FIELDS = tuple(VehicleProfile.model_fields)


def core_vehicle(profile: VehicleProfile, where: str = "vehicle") -> Vehicle:
    """The core's vehicle; a value outside the core's ranges becomes `invalid_vehicle` naming
    the field (`where` says where the profile came from: inline, or a stored vehicle's id)."""
    try:
        return profile.to_core()
    except OutOfRangeError as exc:
        item = ErrorItem(field=f"{where}.{exc.name}", reason="out_of_range", message=str(exc))
        raise InvalidVehicle(str(exc), [item]) from exc
    except ValueError as exc:
        raise InvalidVehicle(
            str(exc), [ErrorItem(reason="invalid_vehicle", message=str(exc))]
        ) from exc


def stored_profile(record: VehicleRecord) -> VehicleProfile:
    """The profile of a stored vehicle. One stored before the documented ranges existed may lie
    outside them: that is `invalid_vehicle` naming the field, never a 500."""
    values = {name: getattr(record, name) for name in PROFILE_FIELDS}
    try:
        return VehicleProfile.model_validate(values)
    except ValidationError as exc:
        items = [
            ErrorItem(
                field=".".join(["vehicle_id", *(str(part) for part in error["loc"])]),
                reason="out_of_range",
                message=error["msg"],
            )
            for error in exc.errors()
        ]
        raise InvalidVehicle(
            f"stored vehicle {record.id!r} is outside the documented ranges; store a new one",
            items,
        ) from exc


def vehicle_out(record: VehicleRecord) -> VehicleOut:
    """As stored, without re-validation (a vehicle stored before the ranges still reads)."""
    return VehicleOut.model_construct(
        **{name: getattr(record, name) for name in VehicleOut.model_fields}
    )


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
        record = self.vehicles.get(vehicle_id, self.tenant_id)
        if record is None:
            raise VehicleNotFound(f"no vehicle with id {vehicle_id!r}")
        return core_vehicle(stored_profile(record), "vehicle_id")
