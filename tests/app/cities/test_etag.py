"""ETag / If-Match on building uploads, and plans use exactly the version they record."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.cities.buildings import BuildingService, VersionPruned
from app.cities.repository import CityRepository
from tests.app.helpers import assert_problem, grid_city, lonlat, new_city


def test_etag_and_if_match(client: TestClient) -> None:
    city_id = new_city(client)
    url = f"/v1/cities/{city_id}/buildings"
    first = client.put(url, json=grid_city(2))
    assert first.headers["ETag"] == '"1"'
    assert client.get(url).headers["ETag"] == '"1"'
    second = client.put(url, json=grid_city(2), headers={"If-Match": '"1"'})
    assert second.status_code == 200 and second.headers["ETag"] == '"2"'
    stale = client.put(url, json=grid_city(3), headers={"If-Match": '"1"'})
    assert_problem(stale, 412, "precondition_failed")
    assert stale.headers["ETag"] == '"2"'
    assert_problem(
        client.put(url, json=grid_city(3), headers={"If-Match": 'W/"2"'}),
        412,
        "precondition_failed",
    )
    city = client.get(f"/v1/cities/{city_id}").json()
    assert city["building_version"] == 2 and city["building_count"] == 4
    listed = client.put(url, json=grid_city(2), headers={"If-Match": '"7", "2"'})
    assert listed.headers["ETag"] == '"3"'
    assert client.put(url, json=grid_city(2), headers={"If-Match": "*"}).status_code == 200


def test_plan_records_the_version_it_used(client: TestClient) -> None:
    city_id = new_city(client)
    client.put(f"/v1/cities/{city_id}/buildings", json=grid_city())
    client.put(f"/v1/cities/{city_id}/buildings", json=grid_city())
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    plan = client.post(
        "/v1/plans",
        json={
            "city_id": city_id,
            "vehicle_id": vehicle_id,
            "depot": lonlat(-150, -150),
            "deliveries": [{"id": "a", "location": lonlat(150, 150), "payload_kg": 1}],
        },
    ).json()
    assert plan["city_version"] == 2
    for feature in plan["route"]["features"]:
        if feature["properties"].get("kind") == "leg":
            assert feature["properties"].get("city_version", 2) == 2


def test_a_pruned_version_is_never_planned_in(client: TestClient) -> None:
    """The read-committed race: the city row says version 1, but by the time its buildings
    are loaded two uploads have pruned them. The model must be of a version that exists in
    full, never version 1 with no buildings."""
    city_id = new_city(client)
    url = f"/v1/cities/{city_id}/buildings"
    client.put(url, json=grid_city())
    resources = client.app.state.resources  # type: ignore[attr-defined]
    with resources.sessionmaker() as session:
        stale_city = CityRepository(session).get(city_id, "default")
        assert stale_city is not None and stale_city.building_version == 1
        session.expunge(stale_city)
    client.put(url, json=grid_city(2))
    client.put(url, json=grid_city(2))
    resources.city_models.drop_city(city_id)
    with resources.sessionmaker() as session:
        service = BuildingService(session, resources, "default")
        with pytest.raises(VersionPruned):
            service._load(city_id, 1)
        model = service.city_model(stale_city)
    assert model.version == 3 and model.building_count == 4
