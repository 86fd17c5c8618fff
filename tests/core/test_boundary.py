"""core/ is a pure library: it never imports the web framework, the database, settings or does
file I/O. This test reads every module's imports and calls, so it fails when one slips in."""

from __future__ import annotations

import ast
from pathlib import Path

CORE = Path(__file__).resolve().parents[2] / "core"
FORBIDDEN_MODULES = {
    "fastapi",
    "starlette",
    "sqlalchemy",
    "alembic",
    "pydantic",
    "pydantic_settings",
    "uvicorn",
    "psycopg",
    "prometheus_client",
    "app",
    "os",
    "pathlib",
    "io",
    "shutil",
    "requests",
    "httpx",
}
FORBIDDEN_CALLS = {"open"}


def _violations(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""]
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            if node.func.id in FORBIDDEN_CALLS:
                found.append(f"{path.name}:{node.lineno} calls {node.func.id}()")
            continue
        else:
            continue
        for name in names:
            if name.split(".")[0] in FORBIDDEN_MODULES:
                found.append(f"{path.name}:{node.lineno} imports {name}")
    return found


def test_core_modules_exist() -> None:
    assert len(list(CORE.rglob("*.py"))) >= 5


def test_core_imports_no_framework_database_settings_or_file_io() -> None:
    problems = [v for path in sorted(CORE.rglob("*.py")) for v in _violations(path)]
    assert problems == []


def test_the_check_catches_a_forbidden_import(tmp_path: Path) -> None:
    module = tmp_path / "bad.py"
    module.write_text("import sqlalchemy\nfrom fastapi import FastAPI\nopen('x')\n")
    assert len(_violations(module)) == 3


CLOCKS = {"perf_counter", "perf_counter_ns", "time", "time_ns", "process_time", "monotonic_ns"}
"""Clocks other than time.monotonic: deadlines handed between the plan layer, the engine and
the leg planner must all be read on the one clock."""


def _other_clocks(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id == "time"
            and node.attr in CLOCKS
        ):
            found.append(f"{path.name}:{node.lineno} reads time.{node.attr}")
        elif isinstance(node, ast.ImportFrom) and node.module == "time":
            found.append(f"{path.name}:{node.lineno} imports from time")
    return found


def test_core_reads_one_clock() -> None:
    problems = [v for path in sorted(CORE.rglob("*.py")) for v in _other_clocks(path)]
    assert problems == []


def test_the_clock_check_catches_another_clock(tmp_path: Path) -> None:
    module = tmp_path / "bad.py"
    module.write_text("import time\nfrom time import monotonic\nt = time.perf_counter()\n")
    assert len(_other_clocks(module)) == 2
