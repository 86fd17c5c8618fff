"""Imports every table so that `Base.metadata` is complete (Alembic's autogenerate, tests)."""

from app.charging_stations.models import ChargingStationRecord
from app.cities.models import BuildingRecord, BuildingVersion, City
from app.db.base import Base
from app.plans.models import PlanRecord
from app.vehicles.models import VehicleRecord

__all__ = [
    "Base",
    "BuildingRecord",
    "BuildingVersion",
    "ChargingStationRecord",
    "City",
    "PlanRecord",
    "VehicleRecord",
]
