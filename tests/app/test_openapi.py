"""The committed OpenAPI document matches the code, and documents the contract."""

from __future__ import annotations

import json

from app.export_openapi import OPENAPI_PATH, openapi_text


def test_committed_openapi_is_current() -> None:
    assert OPENAPI_PATH.read_text(encoding="utf-8") == openapi_text(), (
        "openapi/openapi.json is stale: run `python -m app.export_openapi` and commit it"
    )


def test_every_error_response_is_problem_json() -> None:
    document = json.loads(openapi_text())
    for path, operations in document["paths"].items():
        for method, operation in operations.items():
            for status, response in operation["responses"].items():
                if status.startswith(("4", "5")):
                    assert list(response["content"]) == ["application/problem+json"], (
                        path,
                        method,
                        status,
                    )


def test_heights_are_documented_as_above_ground() -> None:
    document = json.loads(openapi_text())
    assert "above the ground (AGL)" in document["info"]["description"]
    position = document["components"]["schemas"]["PathRequest"]["properties"]["start"]
    assert "AGL" in position["description"]
