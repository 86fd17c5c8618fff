"""Every pinned runtime dependency is used by the code that ships (issue 9.7): imported under
core/ or app/, or, for the few that are used without an import, used the way the table below
says, and checked here. A dependency nothing uses fails this test: remove its pin."""

from __future__ import annotations

import ast
import functools
import importlib.metadata
import re
import tomllib
from pathlib import Path

import sqlalchemy

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ("core", "app")

USED_WITHOUT_IMPORT = {
    "uvicorn": "the ASGI server: the Dockerfile and scripts/serve.sh run `uvicorn app.main:app`",
    "psycopg": "the PostgreSQL driver SQLAlchemy loads for `postgresql+psycopg://` URLs",
}
NOT_YET_USED: dict[str, str] = {}
"""Pinned for work under way; each entry must really be unused, so it is removed the day the
dependency is imported."""


def _normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _runtime_dependencies() -> list[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    names = [re.match(r"[A-Za-z0-9_.-]+", spec) for spec in project["dependencies"]]
    return [_normalise(match.group(0)) for match in names if match]


@functools.cache
def _distributions_of_modules() -> dict[str, set[str]]:
    return {
        module: {_normalise(d) for d in distributions}
        for module, distributions in importlib.metadata.packages_distributions().items()
    }


def _import_names(distribution: str) -> set[str]:
    """The top-level modules a distribution installs (`prometheus-client` ->
    `prometheus_client`)."""
    return {
        module
        for module, distributions in _distributions_of_modules().items()
        if distribution in distributions
    }


def _shipped_imports() -> set[str]:
    modules = set()
    for package in SHIPPED:
        for source in (ROOT / package).rglob("*.py"):
            for node in ast.walk(ast.parse(source.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Import):
                    modules |= {alias.name.split(".")[0] for alias in node.names}
                elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    modules.add(node.module.split(".")[0])
    return modules


def test_every_runtime_dependency_is_used_by_shipped_code() -> None:
    dependencies = _runtime_dependencies()
    assert len(dependencies) >= 13
    imported = _shipped_imports()
    unused = [
        name
        for name in dependencies
        if not _import_names(name) & imported
        and name not in USED_WITHOUT_IMPORT
        and name not in NOT_YET_USED
    ]
    assert not unused, f"pinned but never imported under {SHIPPED}: {unused}"


def test_the_exceptions_are_still_true() -> None:
    dependencies = set(_runtime_dependencies())
    imported = _shipped_imports()
    for name in {**USED_WITHOUT_IMPORT, **NOT_YET_USED}:
        assert name in dependencies, f"{name} is no longer pinned: drop it from the table"
        assert not _import_names(name) & imported, f"{name} is imported now: drop it from the table"
    launchers = (ROOT / "Dockerfile").read_text() + (ROOT / "scripts" / "serve.sh").read_text()
    assert "uvicorn app.main:app" in launchers
    dialect = sqlalchemy.create_engine("postgresql+psycopg://user@127.0.0.1/db").dialect
    assert dialect.driver == "psycopg" and dialect.dbapi.__name__ == "psycopg"
