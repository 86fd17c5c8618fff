"""HTTP endpoints of vehicles."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Response, status

from app.auth.deps import OperatorPrincipal, ReaderPrincipal
from app.common.pagination import Paging
from app.common.responses import created
from app.deps import SessionDep
from app.errors import problem_responses
from app.vehicles.schemas import VehicleCreate, VehicleOut, VehiclePage
from app.vehicles.service import VehicleService

router = APIRouter(prefix="/v1/vehicles", tags=["vehicles"])


def vehicle_reader(session: SessionDep, principal: ReaderPrincipal) -> VehicleService:
    return VehicleService(session, principal.tenant_id)


def vehicle_writer(session: SessionDep, principal: OperatorPrincipal) -> VehicleService:
    return VehicleService(session, principal.tenant_id)


Vehicles = Annotated[VehicleService, Depends(vehicle_reader)]
VehicleAdmin = Annotated[VehicleService, Depends(vehicle_writer)]
VehicleId = Annotated[str, Path(max_length=64)]


@router.post(
    "",
    operation_id="createVehicle",
    status_code=status.HTTP_201_CREATED,
    responses={
        **created("The stored vehicle; `Location` is its URL.", "/v1/vehicles/{vehicle_id}"),
        **problem_responses(400, 422),
    },
)
def create_vehicle(body: VehicleCreate, vehicles: VehicleAdmin, response: Response) -> VehicleOut:
    """Store a vehicle profile; omitted fields take the documented defaults."""
    vehicle = vehicles.create(body)
    response.headers["Location"] = f"{router.prefix}/{vehicle.id}"
    return vehicle


@router.get("", operation_id="listVehicles", responses=problem_responses(422))
def list_vehicles(vehicles: Vehicles, page: Paging) -> VehiclePage:
    return vehicles.page(page)


@router.get("/{vehicle_id}", operation_id="getVehicle", responses=problem_responses(404))
def get_vehicle(vehicle_id: VehicleId, vehicles: Vehicles) -> VehicleOut:
    return vehicles.get(vehicle_id)
