"""Entity tags of building versions (RFC 9110 section 8.8.3): the version number, quoted.
A version never changes once written, so the tag is strong."""

from __future__ import annotations


def version_etag(version: int) -> str:
    return f'"{version}"'


def parse_if_match(header: str | None) -> frozenset[str] | None:
    """The strong tags of an If-Match header (`*` kept as is); None when there is none. Weak
    tags (`W/"3"`) never match under If-Match's strong comparison, so they are dropped."""
    if header is None:
        return None
    tags = set()
    for part in header.split(","):
        tag = part.strip()
        if tag == "*" or (len(tag) >= 2 and tag[0] == tag[-1] == '"'):
            tags.add(tag)
    return frozenset(tags)


def if_match_passes(tags: frozenset[str] | None, version: int) -> bool:
    return tags is None or "*" in tags or version_etag(version) in tags
