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
    Forbidden,
    InvalidToken,
    KeyNotFound,
    Unauthenticated,
    is_connection_error,
)


@dataclass(frozen=True)
class Principal:
    """Who is calling: the key's id (never the key), its tenant, its role, and whether it is a
    platform key (the bootstrap admin, which manages every tenant's keys)."""

    key_id: str
    tenant_id: str
    tenant: str
    role: Role
    platform: bool = False


def _out(key: ApiKey, tenant: str) -> KeyOut:
    return KeyOut(
        id=key.id,
        prefix=None if key.platform else key.prefix,
        role=key.role,  # type: ignore[arg-type]
        tenant=tenant,
        name=key.name,
        created_at=key.created_at,
        revoked_at=key.revoked_at,
        platform=key.platform,
    )


class KeyService:
    """Keys are managed by admins: a platform admin (the bootstrap key) manages every tenant's,
    a tenant admin only its own tenant's and never a platform key, which it does not even see
    listed. Another tenant's key answers 404 to a tenant admin, like a missing one."""

    def __init__(self, session: Session) -> None:
        self.session = session
        self.repo = AuthRepository(session)

    def tenant(self, name: str) -> Tenant:
        """The tenant called `name`, created if new. Its id is its name: names are the
        stable handle operators use, and the migration's `default` tenant follows the rule."""
        return self.repo.tenant_by_name(name) or self.repo.add_tenant(name, tenant_id=name)

    def create(self, body: KeyCreate, by: Principal) -> KeyCreated:
        """POST /v1/keys: a new (never platform) key; a tenant admin only for its tenant."""
        if not by.platform and body.tenant != by.tenant:
            raise Forbidden(f"a tenant admin creates keys of its own tenant ({by.tenant!r}) only")
        return self._store(body, generate_key(), platform=False)

    def create_platform(self, body: KeyCreate, secret: str | None = None) -> KeyCreated:
        """A key from the command line or PLANNER_ADMIN_API_KEY (`secret` fixes its value): an
        admin key made this way is a platform key."""
        return self._store(body, secret or generate_key(), platform=body.role == "admin")

    def _store(self, body: KeyCreate, secret: str, platform: bool) -> KeyCreated:
        tenant = self.tenant(body.tenant)
        record = self.repo.add_key(
            ApiKey(
                tenant_id=tenant.id,
                role=body.role,
                prefix=key_prefix(secret),
                key_hash=key_hash(secret),
                name=body.name,
                platform=platform,
            )
        )
        self.session.commit()
        return KeyCreated(**_out(record, tenant.name).model_dump(), key=secret)

    def ensure(self, secret: str, role: Role, tenant: str, name: str) -> bool:
        """Store `secret` as a platform key unless it is already stored (revoked keys stay
        revoked: the environment cannot resurrect a key an admin has revoked); an admin key
        stored before platform keys existed is made one. True when it was added."""
        existing = self.repo.key_by_hash(key_hash(secret))
        if existing is not None:
            if existing.role == "admin" and not existing.platform:
                existing.platform = True
                self.session.commit()
            return False
        self.create_platform(KeyCreate(role=role, tenant=tenant, name=name), secret=secret)
        return True

    def page(self, tenant: str | None, page: PageParams, by: Principal) -> KeyPage:
        """Every tenant's keys (or one's) for a platform admin; a tenant admin's own tenant's,
        platform keys left out."""
        if not by.platform:
            if tenant is not None and tenant != by.tenant:
                raise Forbidden(f"a tenant admin lists keys of its own tenant ({by.tenant!r}) only")
            tenant = by.tenant
        rows = self.repo.page(tenant, page.cursor, page.limit + 1, include_platform=by.platform)
        items = [_out(key, name) for key, name in rows[: page.limit]]
        next_cursor = items[-1].id if len(rows) > page.limit else None
        return KeyPage(items=items, next_cursor=next_cursor)

    def get(self, key_id: str, by: Principal) -> KeyOut:
        """One key; a tenant admin sees its own tenant's only, never a platform key."""
        record = self._visible(key_id, by)
        tenant = self.session.get(Tenant, record.tenant_id)
        assert tenant is not None
        return _out(record, tenant.name)

    def _visible(self, key_id: str, by: Principal) -> ApiKey:
        """The key, if `by` may see it: any for a platform admin; for a tenant admin, its own
        tenant's keys that are not platform keys (any other answers 404, as a missing one)."""
        record = self.repo.key(key_id)
        if record is None or (
            not by.platform and (record.tenant_id != by.tenant_id or record.platform)
        ):
            raise KeyNotFound(f"no key with id {key_id!r}")
        return record

    def revoke(self, key_id: str, by: Principal) -> None:
        """Revoke a key; revoking a revoked key is a no-op (DELETE is idempotent)."""
        record = self._visible(key_id, by)
        if record.revoked_at is None:
            record.revoked_at = utcnow()
        self.session.commit()

    def authenticate(self, secret: str) -> Principal | None:
        """The principal of an active key, or None. The read transaction is ended before
        returning, so the request's next statement starts a fresh one (SQLite would otherwise
        refuse to upgrade this read to the write of an upload with "database is locked")."""
        try:
            for key_id, tenant_id, tenant, role, digest, platform in self.repo.active_by_prefix(
                key_prefix(secret)
            ):
                if matches(secret, digest):
                    return Principal(key_id, tenant_id, tenant, role, platform)  # type: ignore[arg-type]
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
