"""Key management endpoints (admin keys only: platform admins for every tenant, tenant admins
for their own)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, Response, status

from app.auth.deps import AdminPrincipal
from app.auth.schemas import TENANT_PATTERN, KeyCreate, KeyCreated, KeyOut, KeyPage
from app.auth.service import KeyService
from app.common.pagination import Paging
from app.common.responses import created
from app.deps import SessionDep
from app.errors import problem_responses

router = APIRouter(prefix="/v1/keys", tags=["keys"])


KeyId = Annotated[str, Path(max_length=64)]


@router.post(
    "",
    operation_id="createKey",
    status_code=status.HTTP_201_CREATED,
    responses={
        **created(
            "The new key, with its secret (only here); `Location` is its URL.", "/v1/keys/{key_id}"
        ),
        **problem_responses(400, 403, 422),
    },
)
def create_key(
    body: KeyCreate, session: SessionDep, admin: AdminPrincipal, response: Response
) -> KeyCreated:
    """Create a key (the tenant is created on first use); a tenant admin only for its own
    tenant (else 403 `forbidden`). The key is in this answer only."""
    key = KeyService(session).create(body, admin)
    response.headers["Location"] = f"{router.prefix}/{key.id}"
    return key


@router.get("", operation_id="listKeys", responses=problem_responses(422))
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


@router.get("/{key_id}", operation_id="getKey", responses=problem_responses(404))
def get_key(key_id: KeyId, session: SessionDep, admin: AdminPrincipal) -> KeyOut:
    """One key, revoked or not; never its secret or hash. A tenant admin reads its own
    tenant's keys only (any other is 404 `key_not_found`, as a missing one)."""
    return KeyService(session).get(key_id, admin)


@router.delete(
    "/{key_id}",
    operation_id="revokeKey",
    status_code=status.HTTP_204_NO_CONTENT,
    responses=problem_responses(404),
)
def revoke_key(key_id: KeyId, session: SessionDep, admin: AdminPrincipal) -> None:
    """Revoke a key: from the next request on it answers 401 `invalid_token`. A tenant admin
    revokes its own tenant's keys only: any other is 404 `key_not_found`."""
    KeyService(session).revoke(key_id, admin)
