"""Examples of key management bodies, for the OpenAPI document (the key is not a real one)."""

from __future__ import annotations

from typing import Any

KEY_CREATE: dict[str, Any] = {"role": "dispatcher", "tenant": "default", "name": "dispatch system"}

KEY_CREATED: dict[str, Any] = {
    "id": "01a27789690f2548c1a6a436e95ddb98",
    "prefix": "uavp_EXAMPLE",
    "role": "dispatcher",
    "tenant": "default",
    "name": "dispatch system",
    "created_at": "2026-12-15T02:30:23.759049Z",
    "revoked_at": None,
    "platform": False,
    "key": "uavp_EXAMPLE-this-is-not-a-real-key-000000000",
}

KEY_OUT: dict[str, Any] = {
    "id": "01a27789690f2548c1a6a436e95ddb98",
    "prefix": "uavp_EXAMPLE",
    "role": "dispatcher",
    "tenant": "default",
    "name": "dispatch system",
    "created_at": "2026-12-15T02:30:23.759049Z",
    "revoked_at": None,
    "platform": False,
}
