"""Strict JSON decoding for bodies the service parses itself (large GeoJSON uploads).

Python's json module accepts NaN, Infinity and numbers that overflow to infinity; RFC 8259 does
not, and neither do we: any of them is `malformed_json`, so no non-finite value reaches
validation or the database. A string escape of a lone UTF-16 surrogate (`"\\ud800"`) decodes
to a str that no database can store: `invalid_characters`."""

from __future__ import annotations

import json
import math
import re
from typing import Any

from app.errors import InvalidCharacters, MalformedJson
from app.ops.body_limit import SpooledUpload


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


def decode_upload(upload: SpooledUpload) -> Any:
    """The JSON document of a spooled upload. The file is read whole once (the parse needs the
    text), and only now: while the body was arriving it sat on disk. Lone surrogates are
    looked for only when the scan saw a surrogate escape, so a plain upload pays nothing."""
    document = decode_json(upload.file.read())
    if upload.may_hold_surrogates and _holds_surrogate(document):
        raise InvalidCharacters("unpaired UTF-16 surrogates (\\ud800-\\udfff) are not accepted")
    return document


def _holds_surrogate(document: Any) -> bool:
    """True when a string anywhere in the document (key or value) holds a surrogate code point:
    JSON pairs decode to one code point, so any surrogate left is unpaired."""
    pending = [document]
    while pending:
        value = pending.pop()
        if isinstance(value, str):
            if SURROGATE.search(value):
                return True
        elif isinstance(value, dict):
            pending.extend(value.keys())
            pending.extend(value.values())
        elif isinstance(value, list):
            pending.extend(value)
    return False


SURROGATE = re.compile("[\ud800-\udfff]")
