"""Property: no upload, however malformed, makes the service fail (5xx); a refused upload
stores nothing."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.app.helpers import building, city_with_buildings

JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=5)
        | st.dictionaries(
            st.sampled_from(["type", "coordinates", "height", "id", "x"]), children, max_size=4
        )
    ),
    max_leaves=30,
)
GEOMETRY = st.fixed_dictionaries(
    {
        "type": st.sampled_from(["Polygon", "MultiPolygon", "Point", "LineString", "Nope"]),
        "coordinates": JSON,
    }
)
FEATURE = st.one_of(
    JSON,
    st.fixed_dictionaries(
        {"type": st.just("Feature"), "geometry": GEOMETRY | JSON, "properties": JSON}
    ),
    st.just(building(0, 0, height=12)),
)


@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(features=st.lists(FEATURE, max_size=4), skip=st.booleans())
def test_no_upload_breaks_the_service(client: TestClient, features: list[Any], skip: bool) -> None:
    city_id = city_with_buildings(client)
    before = client.get(f"/v1/cities/{city_id}").json()
    response = client.put(
        f"/v1/cities/{city_id}/buildings",
        json={"type": "FeatureCollection", "features": features},
        params={"on_invalid": "skip" if skip else "reject"},
    )
    assert response.status_code in (200, 422), response.text
    after = client.get(f"/v1/cities/{city_id}").json()
    if response.status_code == 422:
        assert response.headers["content-type"].startswith("application/problem+json")
        assert after["building_version"] == before["building_version"]
    else:
        assert after["building_version"] == before["building_version"] + 1
