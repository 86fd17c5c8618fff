"""Names and ids that people read back (cities, vehicles, stations, buildings, deliveries,
keys): no control characters and no bidirectional overrides.

A control character (C0, C1, DEL) in a name breaks logs and terminals; a bidi override or
isolate (U+202A-U+202E, U+2066-U+2069, and the marks U+200E, U+200F, U+061C) makes a name
display as something else than it is ("Trojan Source"); a line or paragraph separator splits a
log line; a lone surrogate cannot be stored in PostgreSQL text at all. All are refused with the
stable reason `invalid_characters`.
"""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import AfterValidator
from pydantic_core import PydanticCustomError

INVALID_CHARACTERS_REASON = "invalid_characters"

UNSAFE_CHARACTERS = re.compile(
    "[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u2028\u2029\u202a-\u202e\u2066-\u2069\ud800-\udfff]"
)


def has_unsafe_characters(text: str) -> bool:
    return UNSAFE_CHARACTERS.search(text) is not None


def _check_safe(text: str) -> str:
    if has_unsafe_characters(text):
        raise PydanticCustomError(
            INVALID_CHARACTERS_REASON,
            "control, bidirectional-override and unpaired surrogate characters are not accepted",
        )
    return text


SafeName = Annotated[str, AfterValidator(_check_safe)]
"""A string without control, bidi-override or surrogate characters."""
