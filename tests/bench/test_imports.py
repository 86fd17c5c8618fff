"""Every benchmark still imports: they run by hand, so nothing else notices when a rename in
core breaks one (bench.missions imported a name core no longer had)."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"


@pytest.mark.parametrize("module", sorted(p.stem for p in BENCH.glob("*.py")))
def test_the_benchmark_imports(module: str) -> None:
    importlib.import_module(f"bench.{module}")
