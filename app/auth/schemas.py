"""Bodies of the key management endpoints. No response ever carries a key's hash; the key
itself appears once, in the answer to its creation."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from app.auth.examples import KEY_CREATE, KEY_CREATED, KEY_OUT
from app.common.pagination import PageMeta
from app.common.text import SafeName

Role = Literal["admin", "operator", "dispatcher"]
ROLES: tuple[Role, ...] = ("admin", "operator", "dispatcher")
TENANT_PATTERN = r"^[a-z0-9][a-z0-9_-]{0,31}$"

ROLE_DESCRIPTION = (
    "`admin`: manages the keys of its own tenant, and has operator and dispatcher rights in "
    "it (a platform admin, the bootstrap key from PLANNER_ADMIN_API_KEY or `python -m app keys "
    "create --role admin`, manages the keys of every tenant). `operator`: cities, buildings, "
    "charging stations, vehicles. `dispatcher`: paths and plans; reads cities, buildings, "
    "stations and vehicles."
)


class KeyCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [KEY_CREATE]})

    role: Role = Field(description=ROLE_DESCRIPTION)
    tenant: str = Field(
        pattern=TENANT_PATTERN,
        description="Tenant name (created on first use). Resources are visible only to keys "
        "of the tenant that created them. A tenant admin may name only its own tenant.",
    )
    name: SafeName | None = Field(default=None, max_length=200, description="A label for people.")


class KeyOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [KEY_OUT]})

    id: str
    prefix: str | None = Field(
        description="The key's first characters, to recognise it in lists; null for a platform "
        "key (no part of the bootstrap key is ever shown)."
    )
    role: Role
    tenant: str
    name: str | None
    created_at: datetime
    revoked_at: datetime | None
    platform: bool = Field(
        description="A platform key (bootstrap admin) manages the keys of every tenant; only "
        "platform admins see them listed."
    )


class KeyCreated(KeyOut):
    model_config = ConfigDict(json_schema_extra={"examples": [KEY_CREATED]})

    key: str = Field(
        description="The secret, shown only in this answer: send it as "
        "`Authorization: Bearer <key>`. Only its SHA-256 hash is stored."
    )


class KeyPage(PageMeta):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"items": [KEY_OUT], "next_cursor": None}]}
    )

    items: list[KeyOut]
