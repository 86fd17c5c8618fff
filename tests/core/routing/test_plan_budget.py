"""One budget, one clock: every leg gets the lesser of its own budget and what the plan has
left, and a leg that runs out of time is a timeout, never a customer without a leg."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import pytest

from core.model import (
    FailureReason,
    LegFailure,
    LegResult,
    PlanningParams,
    PlanningTimeoutError,
    Vehicle,
)
from core.routing import ChargingStation, Customer, DeliveryJob, RoutingOptions, plan_deliveries
from tests.core.routing.fake_legs import FakeLegPlanner

VEHICLE = Vehicle(battery_wh=60.0, max_payload_kg=5.0)
PLAN_BUDGET_S = 1.0
SLACK_S = 0.25
"""What a plan may take beyond its budget: the service's stated slack (README)."""

JOB = DeliveryJob(
    0.0,
    0.0,
    customers=(
        Customer("near", 300.0, 0.0, 1.0),
        Customer("slow", 0.0, 400.0, 1.0),
        Customer("other", -300.0, 100.0, 1.0),
    ),
    stations=(ChargingStation("s", 0.0, -300.0),),
)


@dataclass
class SlowLegPlanner(FakeLegPlanner):
    """Legs to or from (0, 400) take all the time they are given and then fail for want of
    it, as the real planner does on a hard leg; the others are quick. Records when each leg
    started and the budget it was given."""

    slow_point: tuple[float, float] = (0.0, 400.0)
    budgets: list[tuple[float, float]] = field(default_factory=list)

    def __call__(  # type: ignore[override]
        self,
        start: tuple[float, float, float],
        goal: tuple[float, float, float],
        obstacles: object,
        vehicle: Vehicle,
        params: PlanningParams,
        payload_kg: float,
    ) -> LegResult | LegFailure:
        self.budgets.append((time.monotonic(), params.time_budget_s))
        if any(p[:2] == self.slow_point for p in (start, goal)):
            time.sleep(params.time_budget_s)
            return LegFailure(FailureReason.BUDGET_EXHAUSTED, "the planning time budget ran out")
        return super().__call__(start, goal, obstacles, vehicle, params, payload_kg)


def test_a_slow_leg_gets_only_what_the_plan_has_left() -> None:
    """Each leg's own budget is the whole plan's (as the service sets it), so a leg started
    late must be cut to what is left: the plan then ends within its budget, as a timeout."""
    planner = SlowLegPlanner()
    params = PlanningParams(
        cruise_altitude_m=30.0,
        max_altitude_m=60.0,
        sample_step_m=2.0,
        time_budget_s=PLAN_BUDGET_S,
    )
    began = time.monotonic()
    with pytest.raises(PlanningTimeoutError):
        plan_deliveries(
            JOB,
            None,  # type: ignore[arg-type]
            VEHICLE,
            params,
            RoutingOptions(time_budget_s=PLAN_BUDGET_S),
            leg_planner=planner,
        )
    elapsed = time.monotonic() - began
    deadline = began + PLAN_BUDGET_S
    assert planner.budgets, "no leg was planned"
    for started, budget_s in planner.budgets:
        assert budget_s <= params.time_budget_s
        assert started + budget_s <= deadline + 1e-3, "a leg was given more than was left"
    assert elapsed <= PLAN_BUDGET_S + SLACK_S, f"took {elapsed:.2f} s"


def test_a_leg_out_of_time_is_a_timeout_not_a_wall() -> None:
    """A leg whose own (small) budget runs out while the plan still has time: the customer
    is not reported `no_leg`; the plan is a timeout."""
    planner = SlowLegPlanner()
    params = PlanningParams(
        cruise_altitude_m=30.0, max_altitude_m=60.0, sample_step_m=2.0, time_budget_s=0.01
    )
    with pytest.raises(PlanningTimeoutError, match="ran out of time"):
        plan_deliveries(
            JOB,
            None,  # type: ignore[arg-type]
            VEHICLE,
            params,
            RoutingOptions(time_budget_s=5.0),
            leg_planner=planner,
        )


def test_a_sequencing_solver_that_misses_its_share_does_not_fail_the_plan(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The sequencing share (0.3 s + 20 ms per customer) is a target: on a starved CPU the
    solver missed it and a one-customer plan with a 10 s budget answered `planning_timeout`.
    The paper's savings method orders the job then, within what the plan has left."""
    import core.routing.plan as plan_module

    real_solve = plan_module.solve
    methods: list[str] = []

    def starved(problem: object, method: str, budget_s: float, seed: int) -> object:
        methods.append(method)
        if method != "savings":
            raise PlanningTimeoutError(f"no feasible routes within the budget of {budget_s:g} s")
        return real_solve(problem, method, budget_s, seed)  # type: ignore[arg-type]

    monkeypatch.setattr(plan_module, "solve", starved)
    job = DeliveryJob(0.0, 0.0, (Customer("only", 300.0, 0.0, 1.0),), ())
    options = RoutingOptions(time_budget_s=PLAN_BUDGET_S)
    plan = plan_deliveries(job, None, VEHICLE, PlanningParams(), options, FakeLegPlanner())  # type: ignore[arg-type]
    assert methods == ["hybrid", "savings"]
    assert [stop.id for stop in plan.trips[0].stops] == ["depot", "only", "depot"]
