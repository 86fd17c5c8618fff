"""Issue 10.5: an admin of tenant A listed, minted and revoked the keys of every tenant. Now a
tenant admin manages its own tenant's keys only, a platform admin (the bootstrap key) every
tenant's, and no answer shows any part of a platform key."""

from __future__ import annotations

import secrets

from fastapi.testclient import TestClient
from pydantic import SecretStr

from tests.app.conftest import bearer
from tests.app.helpers import assert_problem

Keys = dict[str, dict[str, str]]


def _ids(client: TestClient, key: str, **params: str) -> set[str]:
    response = client.get("/v1/keys", headers=bearer(key), params=params)
    assert response.status_code == 200, response.text
    return {item["id"] for item in response.json()["items"]}


def _tenants(client: TestClient, key: str) -> set[str]:
    items = client.get("/v1/keys", headers=bearer(key)).json()["items"]
    return {item["tenant"] for item in items}


def test_a_tenant_admin_lists_its_own_tenants_keys_only(client: TestClient, api_keys: Keys) -> None:
    other_admin = api_keys["other"]["admin"]
    assert _tenants(client, other_admin) == {"other"}
    assert _tenants(client, api_keys["default"]["admin"]) == {"default"}
    assert_problem(
        client.get("/v1/keys", headers=bearer(other_admin), params={"tenant": "default"}),
        403,
        "forbidden",
    )
    assert _ids(client, other_admin, tenant="other") == _ids(client, other_admin)
    everything = client.get("/v1/keys", headers=bearer(api_keys["platform"]["admin"])).json()
    assert {item["tenant"] for item in everything["items"]} == {"default", "other"}


def test_a_tenant_admin_mints_keys_of_its_own_tenant_only(
    client: TestClient, api_keys: Keys
) -> None:
    other_admin = bearer(api_keys["other"]["admin"])
    for tenant in ("default", "acme"):
        response = client.post(
            "/v1/keys", json={"role": "dispatcher", "tenant": tenant}, headers=other_admin
        )
        assert_problem(response, 403, "forbidden")
    minted = client.post("/v1/keys", json={"role": "admin", "tenant": "other"}, headers=other_admin)
    assert minted.status_code == 201, minted.text
    assert minted.json()["tenant"] == "other" and minted.json()["platform"] is False
    assert _tenants(client, minted.json()["key"]) == {"other"}


def test_a_tenant_admin_revokes_keys_of_its_own_tenant_only(
    client: TestClient, api_keys: Keys
) -> None:
    platform = api_keys["platform"]["admin"]
    listed = client.get("/v1/keys", headers=bearer(platform)).json()["items"]
    platform_ids = {item["id"] for item in listed if item["platform"]}
    assert platform_ids
    theirs = _ids(client, api_keys["default"]["admin"])
    for key_id in sorted(theirs | platform_ids):
        response = client.delete(f"/v1/keys/{key_id}", headers=bearer(api_keys["other"]["admin"]))
        assert_problem(response, 404, "key_not_found")
    for key_id in sorted(platform_ids):
        response = client.delete(f"/v1/keys/{key_id}", headers=bearer(api_keys["default"]["admin"]))
        assert_problem(response, 404, "key_not_found")
    assert client.get("/v1/cities", headers=bearer(api_keys["default"]["dispatcher"])).is_success
    assert client.get("/v1/cities", headers=bearer(platform)).is_success
    other_admin = bearer(api_keys["other"]["admin"])
    items = client.get("/v1/keys", headers=other_admin).json()["items"]
    dispatcher = next(item["id"] for item in items if item["role"] == "dispatcher")
    assert client.delete(f"/v1/keys/{dispatcher}", headers=other_admin).status_code == 204
    assert_problem(
        client.get("/v1/cities", headers=bearer(api_keys["other"]["dispatcher"])),
        401,
        "invalid_token",
    )


def test_no_part_of_the_bootstrap_key_is_ever_listed(make_client: object) -> None:
    secret = "boot-" + secrets.token_hex(16)
    test_client = make_client(admin_api_key=SecretStr(secret))  # type: ignore[operator]
    keys: Keys = test_client.app.state.test_keys
    for key in (secret, keys["platform"]["admin"], keys["default"]["admin"]):
        listing = test_client.get("/v1/keys", headers=bearer(key))
        assert listing.status_code == 200, listing.text
        text = listing.text
        assert not any(secret[i : i + 6] in text for i in range(len(secret) - 5)), key
        for item in listing.json()["items"]:
            assert (item["prefix"] is None) == item["platform"]
    bootstrap = test_client.get("/v1/keys", headers=bearer(secret)).json()["items"]
    assert any(item["name"] == "PLANNER_ADMIN_API_KEY" and item["platform"] for item in bootstrap)
    tenant_view = test_client.get("/v1/keys", headers=bearer(keys["default"]["admin"])).json()
    assert not any(item["platform"] for item in tenant_view["items"])
