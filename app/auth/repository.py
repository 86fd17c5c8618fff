"""Queries of tenants and keys."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import Row, select
from sqlalchemy.orm import Session

from app.auth.models import ApiKey, Tenant


class AuthRepository:
    def __init__(self, session: Session) -> None:
        self.session = session

    def tenant_by_name(self, name: str) -> Tenant | None:
        return self.session.scalar(select(Tenant).where(Tenant.name == name))

    def add_tenant(self, name: str, tenant_id: str | None = None) -> Tenant:
        tenant = Tenant(name=name)
        if tenant_id is not None:
            tenant.id = tenant_id
        self.session.add(tenant)
        self.session.flush()
        return tenant

    def add_key(self, key: ApiKey) -> ApiKey:
        self.session.add(key)
        self.session.flush()
        return key

    def key(self, key_id: str) -> ApiKey | None:
        return self.session.get(ApiKey, key_id)

    def key_by_hash(self, digest: str) -> ApiKey | None:
        return self.session.scalar(select(ApiKey).where(ApiKey.key_hash == digest))

    def active_by_prefix(self, prefix: str) -> Sequence[Row[str, str, str, str, str, bool]]:
        """(id, tenant id, tenant name, role, hash, platform) of the unrevoked keys with this
        prefix."""
        return self.session.execute(
            select(
                ApiKey.id,
                ApiKey.tenant_id,
                Tenant.name,
                ApiKey.role,
                ApiKey.key_hash,
                ApiKey.platform,
            )
            .join(Tenant, Tenant.id == ApiKey.tenant_id)
            .where(ApiKey.prefix == prefix, ApiKey.revoked_at.is_(None))
        ).all()

    def page(
        self, tenant: str | None, after_id: str | None, limit: int, include_platform: bool
    ) -> Sequence[Row[ApiKey, str]]:
        query = (
            select(ApiKey, Tenant.name)
            .join(Tenant, Tenant.id == ApiKey.tenant_id)
            .order_by(ApiKey.id)
            .limit(limit)
        )
        if tenant is not None:
            query = query.where(Tenant.name == tenant)
        if not include_platform:
            query = query.where(ApiKey.platform.is_(False))
        if after_id is not None:
            query = query.where(ApiKey.id > after_id)
        return self.session.execute(query).all()
