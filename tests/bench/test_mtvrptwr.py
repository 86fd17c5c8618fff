"""The MTVRPTWR reader and checker against the shipped optimum (skips without ../shared)."""

from __future__ import annotations

import pytest
import pyvrp

from bench import mtvrptwr
from bench.mtvrptwr_read import check_solution, read_instance, read_known_solution

INSTANCE = mtvrptwr.DATA / "C201R0.5.vrp"

pytestmark = pytest.mark.skipif(not INSTANCE.exists(), reason=f"{INSTANCE} is not there")


def test_reads_the_instance_and_its_optimum() -> None:
    instance = read_instance(INSTANCE)
    known = read_known_solution(INSTANCE.with_suffix(".sol"))
    assert instance.num_customers == 100
    assert (instance.vehicles, instance.capacity, instance.service) == (8, 1000, 900)
    assert known.optimal and known.cost == 15006
    assert sum(len(trip) for trips in known.vehicles for trip in trips) == 100
    check = check_solution(instance, known.vehicles)
    assert check.feasible, check.errors
    assert check.cost == known.cost


def test_agrees_with_pyvrp_on_the_optimum() -> None:
    data = pyvrp.read(INSTANCE, round_func="dimacs")
    solution = pyvrp.read_solution(INSTANCE.with_suffix(".sol"), data)
    assert solution.is_feasible()
    known = read_known_solution(INSTANCE.with_suffix(".sol"))
    assert mtvrptwr.trips_of(data, solution) == known.vehicles
    outcome = mtvrptwr.judge(INSTANCE, data, solution, seconds=0.0)
    assert outcome.ok and outcome.cost == 15006 and outcome.gap_pct == 0.0


def test_flags_broken_solutions() -> None:
    instance = read_instance(INSTANCE)
    trips = [list(map(list, v)) for v in read_known_solution(INSTANCE.with_suffix(".sol")).vehicles]
    dropped = tuple(tuple(map(tuple, v)) for v in [[trips[0][0][1:]], *trips[1:]])
    assert "1 customers not served" in check_solution(instance, dropped).errors
    merged = [[t for trip in v for t in trip] for v in trips]  # one trip each: too heavy
    heavy = check_solution(instance, tuple((tuple(v),) for v in merged))
    assert any("load over capacity" in e for e in heavy.errors)
    reversed_ = tuple(tuple(tuple(reversed(t)) for t in v) for v in trips)
    assert any("served at" in e for e in check_solution(instance, reversed_).errors)


def test_main_judges_a_run(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def optimum(
        data: pyvrp.ProblemData, _budget_s: float, _seed: int, _cap: int | None
    ) -> pyvrp.Solution:
        return pyvrp.read_solution(INSTANCE.with_suffix(".sol"), data)

    monkeypatch.setitem(mtvrptwr.SOLVERS, "ours", optimum)
    monkeypatch.setitem(mtvrptwr.SOLVERS, "pyvrp", optimum)
    assert mtvrptwr.main(["--instances", "C201R0.5", "--budget-s", "1"]) == 0
    out = capsys.readouterr().out
    assert "ours   mean gap 0.00 %, max 0.00 % (C201R0.5)" in out
    assert "ours costlier than PyVRP alone on: none" in out


def test_unknown_instance_is_refused() -> None:
    with pytest.raises(SystemExit, match="unknown instances: X1"):
        mtvrptwr.instances(["X1"])
