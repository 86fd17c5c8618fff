"""City lifecycle: create, read, list, delete. Buildings live in `buildings.py`."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.cities.models import City
from app.cities.repository import CityRepository
from app.cities.schemas import CityCreate, CityOut, CityPage
from app.common.pagination import PageParams
from app.errors import CityNotFound
from app.resources import Resources


def city_out(city: City) -> CityOut:
    center = None
    if city.center_lon is not None and city.center_lat is not None:
        center = [city.center_lon, city.center_lat]
    return CityOut(
        id=city.id,
        name=city.name,
        center=center,
        center_source=city.center_source,  # type: ignore[arg-type]
        building_version=city.building_version,
        building_count=city.building_count,
        created_at=city.created_at,
    )


class CityService:
    def __init__(self, session: Session, resources: Resources, tenant_id: str) -> None:
        self.session = session
        self.resources = resources
        self.tenant_id = tenant_id
        self.cities = CityRepository(session)

    def create(self, body: CityCreate, city_id: str | None = None) -> CityOut:
        city = City(name=body.name, building_version=0, building_count=0, tenant_id=self.tenant_id)
        if city_id is not None:
            city.id = city_id
        if body.center is not None:
            city.center_lon, city.center_lat = body.center[0], body.center[1]
            city.center_source = "given"
        self.cities.add(city)
        self.session.commit()
        return city_out(city)

    def require(self, city_id: str) -> City:
        city = self.cities.get(city_id, self.tenant_id)
        if city is None:
            raise CityNotFound(f"no city with id {city_id!r}")
        return city

    def get(self, city_id: str) -> CityOut:
        return city_out(self.require(city_id))

    def page(self, page: PageParams) -> CityPage:
        cities = self.cities.page(self.tenant_id, page.cursor, page.limit + 1)
        items = [city_out(city) for city in cities[: page.limit]]
        next_cursor = items[-1].id if len(cities) > page.limit else None
        return CityPage(items=items, next_cursor=next_cursor)

    def delete(self, city_id: str) -> None:
        if not self.cities.delete(city_id, self.tenant_id):
            raise CityNotFound(f"no city with id {city_id!r}")
        self.session.commit()
        self.resources.city_models.drop_city(city_id)
