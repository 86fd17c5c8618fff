"""Repairs to the OpenAPI document FastAPI generates.

FastAPI encodes the whole document with `exclude_none=True`, which also deletes every `null`
inside the examples (`"revoked_at": null` vanishes, and the example of a required nullable
field no longer matches its schema). The schemas' examples are put back as the models declare
them."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel


def _models_with_examples() -> dict[str, list[Any]]:
    """The declared examples of the app's models, by class name (the name FastAPI gives their
    component schemas)."""
    found: dict[str, list[Any]] = {}
    pending: list[type[BaseModel]] = [BaseModel]
    while pending:
        model = pending.pop()
        pending.extend(model.__subclasses__())
        extra = model.__dict__.get("model_config", {}).get("json_schema_extra")
        if model.__module__.startswith("app.") and isinstance(extra, dict) and "examples" in extra:
            if model.__name__ in found:
                raise ValueError(f"two models named {model.__name__} declare examples")
            found[model.__name__] = extra["examples"]
    return found


def restore_examples(openapi: dict[str, Any]) -> dict[str, Any]:
    schemas = openapi.get("components", {}).get("schemas", {})
    for name, examples in _models_with_examples().items():
        if name in schemas:
            schemas[name]["examples"] = examples
    return openapi
