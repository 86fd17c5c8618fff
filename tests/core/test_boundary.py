"""The layering of the house, read from the source: core/ is a pure library (it never imports the
web framework, the database, settings, the benchmarks or does file I/O), the app imports it
from its top level only, and only the airspace checker asks the envelopes whether something is
clear. These tests read every module's imports and calls, so they
fail when one slips in."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "core"
BASELINES = ROOT / "bench" / "baselines"
APP = ROOT / "app"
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
    "bench",
    "tests",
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


ENVELOPE_QUERIES = {
    "containing",
    "segment_conflicts",
    "first_point_conflict",
    "exact_segment_conflict",
    "exact_samples_conflict",
}
"""The envelope layer's raw queries: only the airspace checker turns them into rules."""


def _raw_queries(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    return [
        f"{path.name}:{node.lineno} calls .{node.func.attr}()"
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr in ENVELOPE_QUERIES
    ]


def test_only_the_airspace_checker_asks_the_envelopes_what_is_clear() -> None:
    askers = [*sorted((CORE / "leg").glob("*.py")), *sorted(BASELINES.glob("*.py"))]
    assert len(askers) >= 8
    assert [v for path in askers for v in _raw_queries(path)] == []


def test_the_raw_query_check_catches_one(tmp_path: Path) -> None:
    module = tmp_path / "search.py"
    module.write_text("def f(layer):\n    return layer.containing((0, 0, 0), 1.0, 1.0)\n")
    assert len(_raw_queries(module)) == 1


def _core_internals(path: Path) -> list[str]:
    """Imports of core's subpackages or modules (anything but `core` itself)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            names = [node.module or ""]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            continue
        found += [f"{path.name}:{node.lineno} imports {n}" for n in names if n.startswith("core.")]
    return found


def test_the_app_imports_the_core_from_its_top_level_only() -> None:
    modules = sorted(APP.rglob("*.py"))
    assert len(modules) >= 20
    assert [v for path in modules for v in _core_internals(path)] == []


def test_the_core_internals_check_catches_one(tmp_path: Path) -> None:
    module = tmp_path / "service.py"
    module.write_text(
        "from core.leg.planner import plan_leg\nimport core.model\nfrom core import x\n"
    )
    assert len(_core_internals(module)) == 2


def test_every_public_name_of_the_core_is_exported() -> None:
    import core

    assert sorted(core.__all__) == sorted(set(core.__all__))
    assert all(hasattr(core, name) for name in core.__all__)
