"""Key management endpoints (admin keys only: platform admins for every tenant, tenant admins
for their own)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, status

from app.auth.deps import AdminPrincipal
from app.auth.schemas import TENANT_PATTERN, KeyCreate, KeyCreated, KeyPage
from app.auth.service import KeyService
from app.common.pagination import Paging
from app.deps import SessionDep
from app.errors import problem_responses

router = APIRouter(prefix="/v1/keys", tags=["keys"])


@router.post("", status_code=status.HTTP_201_CREATED, responses=problem_responses(400, 422))
def create_key(body: KeyCreate, session: SessionDep, admin: AdminPrincipal) -> KeyCreated:
    """Create a key (the tenant is created on first use); a tenant admin only for its own
    tenant (else 403 `forbidden`). The key is in this answer only."""
    return KeyService(session).create(body, admin)


@router.get("", responses=problem_responses(422))
def list_keys(
    session: SessionDep,
    admin: AdminPrincipal,
    page: Paging,
    tenant: Annotated[
        str | None, Query(pattern=TENANT_PATTERN, description="Only this tenant's keys.")
    ] = None,
) -> KeyPage:
    """Keys, revoked ones included; never a secret or a hash, and no part of a platform key. A
    platform admin sees every tenant's (or `tenant`'s), a tenant admin its own tenant's only
    (another `tenant` is 403 `forbidden`)."""
    return KeyService(session).page(tenant, page, admin)


@router.delete(
    "/{key_id}", status_code=status.HTTP_204_NO_CONTENT, responses=problem_responses(404)
)
def revoke_key(
    key_id: Annotated[str, Path(max_length=64)], session: SessionDep, admin: AdminPrincipal
) -> None:
    """Revoke a key: from the next request on it answers 401 `invalid_token`. A tenant admin
    revokes its own tenant's keys only: any other is 404 `key_not_found`."""
    KeyService(session).revoke(key_id, admin)
