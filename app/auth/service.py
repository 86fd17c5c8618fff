"""Key management and authentication. Keys are checked against the database on every request
(one indexed query), so a revocation takes effect on the next request in every process."""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session

from app.auth.keys import generate_key, key_hash, key_prefix, matches
from app.auth.models import ApiKey, Tenant
from app.auth.repository import AuthRepository
from app.auth.schemas import KeyCreate, KeyCreated, KeyOut, KeyPage, Role
from app.common.pagination import PageParams
from app.db.base import utcnow
from app.errors import (
    DatabaseUnavailable,
    InvalidToken,
    KeyNotFound,
    Unauthenticated,
    is_connection_error,
)


@dataclass(frozen=True)
class Principal:
    """Who is calling: the key's id (never the key), its tenant and its role."""

    key_id: str
    tenant_id: str
    tenant: str
    role: Role


def _out(key: ApiKey, tenant: str) -> KeyOut:
    return KeyOut(
        id=key.id,
        prefix=key.prefix,
        role=key.role,  # type: ignore[arg-type]
        tenant=tenant,
        name=key.name,
        created_at=key.created_at,
        revoked_at=key.revoked_at,
    )


class KeyService:
    def __init__(self, session: Session) -> None:
        self.session = session
        self.repo = AuthRepository(session)

    def tenant(self, name: str) -> Tenant:
        """The tenant called `name`, created if new. Its id is its name: names are the
        stable handle operators use, and the migration's `default` tenant follows the rule."""
        return self.repo.tenant_by_name(name) or self.repo.add_tenant(name, tenant_id=name)

    def create(self, body: KeyCreate, secret: str | None = None) -> KeyCreated:
        """A new key for `body.tenant`; `secret` fixes its value (the bootstrap key)."""
        tenant = self.tenant(body.tenant)
        secret = secret or generate_key()
        record = self.repo.add_key(
            ApiKey(
                tenant_id=tenant.id,
                role=body.role,
                prefix=key_prefix(secret),
                key_hash=key_hash(secret),
                name=body.name,
            )
        )
        self.session.commit()
        return KeyCreated(**_out(record, tenant.name).model_dump(), key=secret)

    def ensure(self, secret: str, role: Role, tenant: str, name: str) -> bool:
        """Store `secret` as a key unless it is already stored (revoked keys stay revoked: the
        environment cannot resurrect a key an admin has revoked). True when it was added."""
        if self.repo.key_by_hash(key_hash(secret)) is not None:
            return False
        self.create(KeyCreate(role=role, tenant=tenant, name=name), secret=secret)
        return True

    def page(self, tenant: str | None, page: PageParams) -> KeyPage:
        rows = self.repo.page(tenant, page.cursor, page.limit + 1)
        items = [_out(key, name) for key, name in rows[: page.limit]]
        next_cursor = items[-1].id if len(rows) > page.limit else None
        return KeyPage(items=items, next_cursor=next_cursor)

    def revoke(self, key_id: str) -> None:
        """Revoke a key; revoking a revoked key is a no-op (DELETE is idempotent)."""
        record = self.repo.key(key_id)
        if record is None:
            raise KeyNotFound(f"no key with id {key_id!r}")
        if record.revoked_at is None:
            record.revoked_at = utcnow()
        self.session.commit()

    def authenticate(self, secret: str) -> Principal | None:
        """The principal of an active key, or None. The read transaction is ended before
        returning, so the request's next statement starts a fresh one (SQLite would otherwise
        refuse to upgrade this read to the write of an upload with "database is locked")."""
        try:
            for key_id, tenant_id, tenant, role, digest in self.repo.active_by_prefix(
                key_prefix(secret)
            ):
                if matches(secret, digest):
                    return Principal(key_id, tenant_id, tenant, role)  # type: ignore[arg-type]
            return None
        finally:
            self.session.rollback()


MAX_KEY_LENGTH = 200


def principal_of_header(header: str | None, session: Session) -> Principal:
    """The principal of an `Authorization: Bearer <key>` header (RFC 6750). No header: 401
    `unauthenticated`; anything else than a good, active key: 401 `invalid_token`. A database
    that cannot be reached is 503 `database_unavailable`, never a 401."""
    if header is None:
        raise Unauthenticated()
    scheme, _, secret = header.strip().partition(" ")
    secret = secret.strip()
    if (
        scheme.lower() != "bearer"
        or not secret
        or len(secret) > MAX_KEY_LENGTH
        or not (secret.isascii() and secret.isprintable())
    ):
        raise InvalidToken("expected `Authorization: Bearer <key>`")
    try:
        principal = KeyService(session).authenticate(secret)
    except SQLAlchemyError as exc:
        if is_connection_error(exc):
            raise DatabaseUnavailable("the database did not answer; retry later") from exc
        raise
    if principal is None:
        raise InvalidToken("unknown or revoked key")
    return principal
