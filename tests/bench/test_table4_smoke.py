"""Smoke test of the Table 4 harness: one instance, tiny budgets, every path verified.

Skips cleanly where OMPL is not importable (the RRT baselines need it)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ompl")

from bench import table4
from bench.baselines import judge
from bench.scenarios import table3_instance
from core.airspace.obstacles import ObstacleIndex
from core.model import PlanningParams, Vehicle


def test_quick_run_writes_verified_rows(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    runs: list[table4.Run] = []
    original = table4._run

    def keep(*args: object, **kwargs: object) -> table4.Run:
        run = original(*args, **kwargs)  # type: ignore[arg-type]
        runs.append(run)
        return run

    monkeypatch.setattr(table4, "_run", keep)
    assert (
        table4.main(
            [
                "--quick",
                "--instances",
                "E1",
                "--rrt-budgets",
                "0.3",
                "--reference-budget",
                "5",
                "--out",
                str(tmp_path),
                "--no-plots",
            ]
        )
        == 0
    )

    with (tmp_path / "table4.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0].keys()) == table4.CSV_COLUMNS
    assert {r["algorithm"] for r in rows} >= {
        "ours",
        "paper",
        "tg3d",
        "sas",
        "apf",
        "rrtconnect",
        "rrtstar_0.3s",
        "reference",
    }

    scenario = table3_instance("E1", 0)
    index = ObstacleIndex(scenario.buildings)
    vehicle = Vehicle(vertical_takeoff=False)
    params = PlanningParams(cruise_altitude_m=60.0, max_altitude_m=90.0, safety_distance_m=5.0)
    for run in runs:
        if run.samples is None:
            assert run.failed
            continue
        assert judge(run.samples, index, vehicle, params) == [], run.algorithm
        assert np.allclose(run.samples[0], scenario.start)
        assert np.allclose(run.samples[-1], scenario.goal)
    ours = next(r for r in runs if r.algorithm == "ours")
    assert not ours.failed
    best = min(r.energy_wh for r in runs if not r.failed)
    assert ours.energy_wh <= best * 1.01
