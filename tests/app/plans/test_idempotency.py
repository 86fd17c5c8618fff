"""Idempotency-Key on POST /v1/plans: replay (also from a new app on the same database),
reuse with another body, in progress, abandoned claims, tenants, 4xx replay, expiry."""

from __future__ import annotations

from collections.abc import Callable
from datetime import timedelta

from fastapi.testclient import TestClient
from sqlalchemy import func, select, update

from app.db.base import utcnow
from app.idempotency.models import IdempotencyRecord
from app.idempotency.service import purge_expired
from app.plans.models import PlanRecord
from tests.app.conftest import bearer
from tests.app.helpers import assert_problem, city_with_buildings, lonlat


def _job(client: TestClient) -> dict[str, object]:
    city_id = city_with_buildings(client)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    return {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "depot": lonlat(-150, -150),
        "deliveries": [{"id": "a", "location": lonlat(150, 150), "payload_kg": 1}],
    }


def _sessionmaker(client: TestClient):  # type: ignore[no-untyped-def]
    return client.app.state.resources.sessionmaker  # type: ignore[attr-defined]


def _plan_count(client: TestClient) -> int:
    with _sessionmaker(client)() as session:
        return int(session.scalar(select(func.count()).select_from(PlanRecord)) or 0)


def test_same_key_same_body_same_plan_even_after_restart(
    client: TestClient, make_client: Callable[..., TestClient]
) -> None:
    job = _job(client)
    headers = {"Idempotency-Key": '"job-1"'}
    first = client.post("/v1/plans", json=job, headers=headers)
    assert first.status_code == 201, first.text
    assert "Idempotent-Replayed" not in first.headers
    again = client.post("/v1/plans", json=dict(reversed(list(job.items()))), headers=headers)
    assert again.status_code == 201
    assert again.json() == first.json()
    assert again.headers["Idempotent-Replayed"] == "true"
    bare = client.post("/v1/plans", json=job, headers={"Idempotency-Key": "job-1"})
    assert bare.json()["id"] == first.json()["id"]
    restarted = make_client()
    restarted.headers["Authorization"] = client.headers["Authorization"]
    replay = restarted.post("/v1/plans", json=job, headers=headers)
    assert replay.status_code == 201 and replay.json() == first.json()
    assert _plan_count(client) == 1
    assert client.post("/v1/plans", json=job).json()["id"] != first.json()["id"]


def test_same_key_other_body_is_422(client: TestClient) -> None:
    job = _job(client)
    headers = {"Idempotency-Key": "job-2"}
    assert client.post("/v1/plans", json=job, headers=headers).status_code == 201
    other = {**job, "deliveries": [{"id": "b", "location": lonlat(150, 150), "payload_kg": 2}]}
    assert_problem(
        client.post("/v1/plans", json=other, headers=headers), 422, "idempotency_key_reused"
    )


def test_retry_while_in_progress_is_409_and_abandoned_claims_are_taken_over(
    client: TestClient,
) -> None:
    job = _job(client)
    headers = {"Idempotency-Key": "job-3"}
    first = client.post("/v1/plans", json=job, headers=headers)
    with _sessionmaker(client)() as session:
        session.execute(
            update(IdempotencyRecord).values(state="in_progress", plan_id=None, locked_at=utcnow())
        )
        session.commit()
    response = client.post("/v1/plans", json=job, headers=headers)
    assert_problem(response, 409, "idempotency_request_in_progress")
    assert "Retry-After" in response.headers
    with _sessionmaker(client)() as session:  # the first process died long ago
        session.execute(update(IdempotencyRecord).values(locked_at=utcnow() - timedelta(hours=1)))
        session.commit()
    taken_over = client.post("/v1/plans", json=job, headers=headers)
    assert taken_over.status_code == 201
    assert taken_over.json()["id"] != first.json()["id"]
    assert client.post("/v1/plans", json=job, headers=headers).json() == taken_over.json()


def test_keys_are_per_tenant(client: TestClient, api_keys: dict[str, dict[str, str]]) -> None:
    job = _job(client)
    headers = {"Idempotency-Key": "shared"}
    mine = client.post("/v1/plans", json=job, headers=headers)
    theirs = client.post(
        "/v1/plans", json=job, headers={**headers, **bearer(api_keys["other"]["dispatcher"])}
    )
    assert mine.status_code == 201
    assert_problem(theirs, 404, "city_not_found")


def test_a_problem_answer_is_replayed(client: TestClient) -> None:
    job = {**_job(client), "vehicle_id": "0" * 32}
    headers = {"Idempotency-Key": "job-4"}
    assert_problem(client.post("/v1/plans", json=job, headers=headers), 404, "vehicle_not_found")
    replay = client.post("/v1/plans", json=job, headers=headers)
    assert_problem(replay, 404, "vehicle_not_found")
    assert replay.headers["Idempotent-Replayed"] == "true"


def test_keys_expire_after_the_ttl(client: TestClient) -> None:
    job = _job(client)
    headers = {"Idempotency-Key": "job-5"}
    first = client.post("/v1/plans", json=job, headers=headers).json()
    with _sessionmaker(client)() as session:
        record = session.scalars(select(IdempotencyRecord)).one()
        assert record.expires_at - record.created_at >= timedelta(hours=24)
        session.execute(update(IdempotencyRecord).values(expires_at=utcnow()))
        session.commit()
    second = client.post("/v1/plans", json=job, headers=headers).json()
    assert second["id"] != first["id"]
    with _sessionmaker(client)() as session:
        session.execute(update(IdempotencyRecord).values(expires_at=utcnow()))
        session.commit()
        assert purge_expired(session) == 1


def test_bad_keys(client: TestClient) -> None:
    job = _job(client)
    for key in ["x" * 300, "   "]:
        response = client.post("/v1/plans", json=job, headers={"Idempotency-Key": key})
        assert response.status_code == 422, key
