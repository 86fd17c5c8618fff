"""Strict JSON decoding for bodies the service parses itself (large GeoJSON uploads).

Python's json module accepts NaN, Infinity and numbers that overflow to infinity; RFC 8259 does
not, and neither do we: any of them is `malformed_json`, so no non-finite value reaches
validation or the database."""

from __future__ import annotations

import json
import math
from typing import Any

from app.errors import MalformedJson


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not valid JSON")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"number {text} is out of range")
    return value


def decode_json(body: bytes) -> Any:
    try:
        return json.loads(body, parse_constant=_reject_constant, parse_float=_finite_float)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise MalformedJson(str(exc)) from exc
