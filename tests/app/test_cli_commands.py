"""The Typer commands against a temporary SQLite database (typer's CliRunner): import a city
with a progress bar, plan a job, export its missions, render it; the old commands keep their
names and flags."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from app.cli import cli
from tests.app.helpers import grid_city, lonlat


@pytest.fixture
def env(tmp_path: Path) -> dict[str, str]:
    return {"PLANNER_DATABASE_URL": f"sqlite:///{tmp_path / 'cli.db'}"}


def _run(env: dict[str, str], *args: str) -> str:
    result = CliRunner().invoke(cli, list(args), env=env)
    assert result.exit_code == 0, (result.output, result.exception)
    return result.output


def test_import_plan_export_and_render(env: dict[str, str], tmp_path: Path) -> None:
    city_file = tmp_path / "grid.geojson"
    document = grid_city(count=3, spacing_m=120, height=35)
    for feature in document["features"]:
        feature["properties"] = {"measuredHeight": feature["properties"]["height"]}
    city_file.write_text(json.dumps(document))
    output = _run(
        env, "import-city", str(city_file), "--height-property", "measuredHeight", "--name", "g"
    )
    assert "reading" in output and "building the obstacle index" in output
    uploaded = json.loads(output.strip().splitlines()[-1])
    assert uploaded["building_count"] == 9 and uploaded["version"] == 1
    _run(env, "seed-demo")
    job = {
        "city_id": uploaded["city_id"],
        "vehicle_id": "demo",
        "depot": lonlat(-180, -180),
        "deliveries": [{"id": "c1", "location": lonlat(180, 180), "payload_kg": 1.0}],
    }
    job_file = tmp_path / "job.json"
    job_file.write_text(json.dumps(job))
    route_file = tmp_path / "plan.geojson"
    plan_id = _run(env, "plan", str(job_file), "-o", str(route_file)).strip().splitlines()[-1]
    route = json.loads(route_file.read_text())
    assert route["type"] == "FeatureCollection" and route["altitude_reference"] == "AGL"

    mission_file = tmp_path / "trip.plan"
    output = _run(env, "export", plan_id, "--format", "qgc", "--trip", "0", "-o", str(mission_file))
    mission = json.loads(mission_file.read_text())
    assert mission["fileType"] == "Plan" and mission["mission"]["items"][0]["command"] == 22
    assert "Mission-Waypoints" in output
    wpl_file = tmp_path / "trip.waypoints"
    _run(env, "export", plan_id, "--format", "mavlink", "--trip", "0", "-o", str(wpl_file))
    assert wpl_file.read_text().startswith("QGC WPL 110\n")

    picture = tmp_path / "plan.png"
    _run(env, "render", plan_id, "-o", str(picture))
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert picture.stat().st_size > 20_000


def test_errors_are_reported_with_their_code(env: dict[str, str]) -> None:
    result = CliRunner().invoke(cli, ["export", "no-such-plan"], env=env)
    assert result.exit_code == 1
    assert "plan_not_found" in result.output


def test_keys_create_keeps_its_flags(env: dict[str, str]) -> None:
    output = _run(env, "keys", "create", "--role", "dispatcher", "--tenant", "acme", "--name", "x")
    assert output.startswith("uavp_")
    refused = CliRunner().invoke(
        cli, ["keys", "create", "--role", "root", "--tenant", "a"], env=env
    )
    assert refused.exit_code != 0
