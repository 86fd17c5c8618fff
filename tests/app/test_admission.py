"""Fair sharing of the planner: a tenant saturating it never makes another tenant's short
request wait for its own, and no request answers after its budget plus the slack (it answers
503 `planner_busy` with Retry-After instead of waiting past it)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from app.admission import PlanningGate
from app.errors import PlannerBusy
from app.planning import ANSWER_SLACK_S
from core.leg.planner import plan_leg
from core.model import FailureReason, LegFailure, LegResult, PlanningParams, Vehicle
from tests.app.conftest import bearer
from tests.app.helpers import assert_problem, city_with_buildings, grid_city, lonlat

MakeClient = Callable[..., TestClient]


@contextmanager
def _held(gate: PlanningGate, tenant: str, deadline_s: float = 60.0) -> Iterator[threading.Event]:
    """Hold a slot of `tenant` from another thread until the yielded event is set."""
    release, holding = threading.Event(), threading.Event()

    def hold() -> None:
        now = time.monotonic()
        with gate.slot(tenant, now + 5.0, now + deadline_s):
            holding.set()
            release.wait(10)

    thread = threading.Thread(target=hold)
    thread.start()
    assert holding.wait(5)
    try:
        yield release
    finally:
        release.set()
        thread.join(5)


def _wait(
    gate: PlanningGate, tenant: str, wait_s: float, admitted: list[str] | None = None
) -> float:
    """Seconds until `tenant` got a slot (released at once; noted in `admitted`)."""
    began = time.monotonic()
    with gate.slot(tenant, began + wait_s, began + 60.0):
        if admitted is not None:
            admitted.append(tenant)
        return time.monotonic() - began


def test_a_tenant_holds_at_most_its_share() -> None:
    gate = PlanningGate(slots=2, per_tenant=1)
    with _held(gate, "a"):
        with pytest.raises(PlannerBusy):
            _wait(gate, "a", 0.2)
        assert _wait(gate, "b", 0.2) < 0.1


def test_a_freed_slot_goes_to_the_tenant_with_fewest_in_flight() -> None:
    """Tenant a holds both slots and has a request queued before b's: the first slot that
    frees goes to b."""
    gate = PlanningGate(slots=2, per_tenant=2)
    admitted: list[str] = []
    with _held(gate, "a") as first, _held(gate, "a"):
        queued = []
        for tenant in ("a", "b"):
            thread = threading.Thread(target=_wait, args=(gate, tenant, 5.0, admitted))
            thread.start()
            queued.append(thread)
            time.sleep(0.05)
        assert admitted == []
        first.set()
        for thread in queued:
            thread.join(5)
    assert admitted == ["b", "a"], "b should be admitted before a's own queued request"


def test_busy_answers_retry_after_from_the_holders_deadlines() -> None:
    gate = PlanningGate(slots=1, per_tenant=1)
    with _held(gate, "a", deadline_s=3.2), pytest.raises(PlannerBusy) as busy:
        _wait(gate, "b", 0.05)
    assert busy.value.headers is not None
    assert busy.value.headers["Retry-After"] in ("3", "4")
    assert gate.in_flight() == 0


class HeldLegs:
    """Legs to the held goal block until released (or until their budget runs out, when
    they fail for want of time, as the real planner does); the others are real."""

    def __init__(self, held_goal_m: tuple[float, float]) -> None:
        self.held_goal_m = held_goal_m
        self.release = threading.Event()

    def __call__(
        self,
        start: tuple[float, float, float],
        goal: tuple[float, float, float],
        obstacles: Any,
        vehicle: Vehicle,
        params: PlanningParams,
        payload_kg: float,
    ) -> LegResult | LegFailure:
        held = abs(goal[0] - self.held_goal_m[0]) < 1 and abs(goal[1] - self.held_goal_m[1]) < 1
        if held and not self.release.wait(params.time_budget_s):
            return LegFailure(FailureReason.BUDGET_EXHAUSTED, "the budget ran out")
        return plan_leg(start, goal, obstacles, vehicle, params, payload_kg)


def test_one_tenant_saturating_the_planner_does_not_hold_up_another(
    make_client: MakeClient,
) -> None:
    """Tenant A sends four slow paths to a two-slot planner; tenant B's short path is answered
    while A's first is still planning, and every one of A's answers (a timeout, or 503
    planner_busy with Retry-After for those that could not start in time) comes within its
    budget plus the slack. Before, B queued behind A's backlog."""
    budget_s = 2.0
    client = make_client(planning_concurrency=2, planning_time_budget_s=budget_s)
    keys = client.app.state.test_keys  # type: ignore[attr-defined]
    city_a = city_with_buildings(client, grid_city(count=3, spacing_m=100, height=40))
    city_b = client.post(
        "/v1/cities", json={"name": "b", "center": list(grid_center())}, headers=_b(keys)
    ).json()["id"]
    uploaded = client.put(
        f"/v1/cities/{city_b}/buildings", json=grid_city(count=3), headers=_b(keys)
    )
    assert uploaded.status_code == 200, uploaded.text
    held = HeldLegs(held_goal_m=(160.0, 150.0))
    resources = client.app.state.resources  # type: ignore[attr-defined]
    resources.leg_planner = held
    slow = {"city_id": city_a, "vehicle": {}, "start": lonlat(-160, -160), "goal": lonlat(160, 150)}
    short = {"city_id": city_b, "vehicle": {}, "start": lonlat(-160, -160), "goal": lonlat(150, 0)}

    def timed_post(body: dict[str, Any], headers: dict[str, str]) -> tuple[httpx.Response, float]:
        began = time.monotonic()
        response = client.post("/v1/paths", json=body, headers=headers)
        return response, time.monotonic() - began

    with ThreadPoolExecutor(max_workers=4) as pool:
        backlog = [pool.submit(timed_post, slow, {}) for _ in range(4)]
        deadline = time.monotonic() + 5.0
        while resources.planning_gate.in_flight("default") < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert resources.planning_gate.in_flight("default") == 1, "A holds at most its share"
        answer, waited_s = timed_post(short, _b(keys))
        assert answer.status_code == 200, answer.text
        assert not held.release.is_set() and resources.planning_gate.in_flight("default") == 1, (
            "B was answered only after A's slow path"
        )
        results = [future.result() for future in backlog]
    assert waited_s < budget_s
    for response, elapsed_s in results:
        assert elapsed_s <= budget_s + ANSWER_SLACK_S, f"answered after {elapsed_s:.2f} s"
        if response.status_code == 503:
            assert_problem(response, 503, "planner_busy")
            assert int(response.headers["Retry-After"]) >= 1
        else:
            assert_problem(response, 422, "planning_timeout")
    assert any(r.status_code == 503 for r, _ in results), "A's backlog should be refused"


def grid_center() -> tuple[float, float]:
    from tests.app.helpers import CENTER

    return CENTER


def _b(keys: dict[str, dict[str, str]]) -> dict[str, str]:
    return bearer(keys["other"]["admin"])
