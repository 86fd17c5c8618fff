"""Tenants and their API keys. A key is stored only as its SHA-256 hash plus a short prefix:
the prefix finds the candidate rows by index, the hash (compared in constant time) decides.
An admin key is a tenant's admin unless it is a platform key (`platform`)."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import Boolean, ForeignKey, String
from sqlalchemy.orm import Mapped, mapped_column

from app.db.base import ID_LENGTH, Base, CreatedAtMixin, UTCDateTime, new_id

DEFAULT_TENANT_ID = "default"
"""The tenant that owned every resource before tenants existed (see migration 0002)."""


class Tenant(CreatedAtMixin, Base):
    __tablename__ = "tenants"

    id: Mapped[str] = mapped_column(String(ID_LENGTH), primary_key=True, default=new_id)
    name: Mapped[str] = mapped_column(String(64), unique=True)


class ApiKey(CreatedAtMixin, Base):
    __tablename__ = "api_keys"

    id: Mapped[str] = mapped_column(String(ID_LENGTH), primary_key=True, default=new_id)
    tenant_id: Mapped[str] = mapped_column(
        String(ID_LENGTH), ForeignKey("tenants.id", ondelete="CASCADE"), index=True
    )
    role: Mapped[str] = mapped_column(String(16))
    prefix: Mapped[str] = mapped_column(String(16), index=True)
    key_hash: Mapped[str] = mapped_column(String(64), unique=True)
    name: Mapped[str | None] = mapped_column(String(200))
    revoked_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    platform: Mapped[bool] = mapped_column(Boolean, default=False)
    """A platform key (the bootstrap admin) manages the keys of every tenant; no response ever
    shows any part of one."""
