"""Problem types (RFC 9457 section 3.1.1): every code's `type` is `/problems/{code}`, and the
service itself serves a short page there, to anyone (a client without a key must be able to
read what `unauthenticated` means)."""

from __future__ import annotations

import re
from html import escape

from fastapi.testclient import TestClient

from app.errors import CATALOGUE, ProblemError
from tests.app.helpers import assert_problem


def test_every_code_in_the_catalogue_has_a_page(client: TestClient) -> None:
    client.headers.pop("Authorization")
    assert len(CATALOGUE) >= 40
    for code, problem in CATALOGUE.items():
        page = client.get(problem.uri)
        assert page.status_code == 200, code
        assert page.headers["content-type"].startswith("text/html")
        assert f"<code>{code}</code>" in page.text
        assert str(problem.status) in page.text
        assert "What it means" in page.text and "What to do" in page.text
        assert escape(problem.meaning.split("`")[0][:30]) in page.text


def test_the_index_links_every_page(client: TestClient) -> None:
    client.headers.pop("Authorization")
    index = client.get("/problems")
    assert index.status_code == 200
    for problem in CATALOGUE.values():
        assert f'href="{problem.uri}"' in index.text


def test_an_answered_problem_links_to_its_page(client: TestClient) -> None:
    missing = assert_problem(client.get("/v1/cities/nope"), 404, "city_not_found")
    assert missing["type"] == "/problems/city_not_found"
    page = client.get(missing["type"])
    assert page.status_code == 200 and "City not found" in page.text
    key = client.headers.pop("Authorization")
    unauthenticated = client.get("/v1/cities")
    assert unauthenticated.json()["type"] == "/problems/unauthenticated"
    client.headers["Authorization"] = key
    routing = assert_problem(client.delete("/v1/vehicles"), 405, "method_not_allowed")
    assert routing["type"] == "/problems/method_not_allowed"


def test_a_leg_failure_has_its_own_type_and_title(client: TestClient) -> None:
    from tests.app.helpers import city_with_buildings, lonlat

    city_id = city_with_buildings(client)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    body = {"city_id": city_id, "vehicle_id": vehicle_id, "start": lonlat(0, 0)}
    problem = assert_problem(
        client.post("/v1/paths", json={**body, "goal": lonlat(150, 150)}),
        422,
        "start_in_safety_zone",
    )
    assert problem["type"] == "/problems/start_in_safety_zone"
    assert problem["title"] == CATALOGUE["start_in_safety_zone"].title


def test_an_unknown_code_has_no_page(client: TestClient) -> None:
    assert_problem(client.get("/problems/no_such_code"), 404, "not_found")


def test_pages_escape_what_they_show(client: TestClient) -> None:
    page = client.get("/problems/invalid_characters").text
    assert "<script" not in page and "\x00" not in page
    assert "<code>\\u0000</code>" in page
    assert "The API key&#x27;s role" in client.get("/problems/forbidden").text


def _subclasses(cls: type[ProblemError]) -> list[type[ProblemError]]:
    return [cls, *(s for sub in cls.__subclasses__() for s in _subclasses(sub))]


def test_the_catalogue_holds_every_error_class_as_it_declares_itself() -> None:
    for cls in _subclasses(ProblemError):
        entry = CATALOGUE[cls.code]
        assert (entry.status, entry.title) == (cls.status, cls.title), cls
    for code, entry in CATALOGUE.items():
        assert re.fullmatch(r"[a-z][a-z0-9_]*", code) and entry.code == code
        assert entry.meaning and entry.remedy and entry.uri == f"/problems/{code}"
        assert entry.meaning.isprintable() and entry.remedy.isprintable()
