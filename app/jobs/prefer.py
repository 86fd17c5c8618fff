"""The `Prefer` request header (RFC 7240): a comma-separated list of preferences, each a token
with optional `=value` and `;parameters`, names case-insensitive."""

from __future__ import annotations

RESPOND_ASYNC = "respond-async"


def preferences(header: str | None) -> set[str]:
    if not header:
        return set()
    names = set()
    for item in header.split(","):
        name = item.split(";", 1)[0].split("=", 1)[0].strip().lower()
        if name:
            names.add(name)
    return names


def prefers_async(header: str | None) -> bool:
    return RESPOND_ASYNC in preferences(header)
