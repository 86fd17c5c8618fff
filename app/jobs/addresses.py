"""Which callback URLs the service may call (against server-side request forgery): http or
https, and a host that is allowed by name (PLANNER_CALLBACK_ALLOWED_HOSTS) or whose every
address is public or inside PLANNER_CALLBACK_ALLOWED_NETWORKS. Loopback, private, link-local
(cloud metadata), multicast and reserved addresses are refused by default. The check runs at
submission (422) and again at each delivery, which then connects to the address it checked,
so a name that resolves elsewhere later (DNS rebinding) cannot redirect it."""

from __future__ import annotations

import ipaddress
import socket
from dataclasses import dataclass
from urllib.parse import urlsplit

from app.errors import CallbackUrlNotAllowed
from app.settings import Settings

IPAddress = ipaddress.IPv4Address | ipaddress.IPv6Address


@dataclass(frozen=True)
class Target:
    """A checked callback destination: connect to `address`, name `host` (Host, TLS SNI)."""

    scheme: str
    host: str
    port: int
    address: str


def _resolve(host: str, port: int) -> list[IPAddress]:
    try:
        literal = ipaddress.ip_address(host)
    except ValueError:
        pass
    else:
        return [literal]
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError) as exc:
        raise CallbackUrlNotAllowed(f"the host {host!r} does not resolve") from exc
    return [ipaddress.ip_address(str(info[4][0]).split("%")[0]) for info in infos]


def _allowed(address: IPAddress, settings: Settings) -> bool:
    if isinstance(address, ipaddress.IPv6Address) and address.ipv4_mapped is not None:
        address = address.ipv4_mapped
    networks = [ipaddress.ip_network(n, strict=False) for n in settings.callback_allowed_networks]
    if any(address in network for network in networks):
        return True
    return address.is_global and not address.is_multicast


def check_callback_url(url: str, settings: Settings) -> Target:
    """The destination to connect to, or 422 `callback_url_not_allowed`."""
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise CallbackUrlNotAllowed("callback_url must be an http or https URL with a host")
    if parts.username or parts.password:
        raise CallbackUrlNotAllowed("callback_url must not carry credentials")
    host = parts.hostname.lower().rstrip(".")
    port = parts.port or (443 if parts.scheme == "https" else 80)
    addresses = _resolve(host, port)
    if not addresses:
        raise CallbackUrlNotAllowed(f"the host {host!r} does not resolve")
    by_name = host in {name.lower().rstrip(".") for name in settings.callback_allowed_hosts}
    refused = [a for a in addresses if not (by_name or _allowed(a, settings))]
    if refused:
        raise CallbackUrlNotAllowed(
            f"{host!r} resolves to {refused[0]}, which is not a public address and not in "
            "PLANNER_CALLBACK_ALLOWED_NETWORKS"
        )
    return Target(parts.scheme, host, port, str(addresses[0]))
