"""Test-wide settings: hypothesis runs without a shared example database under CI, so every
CI run draws the same examples from the tests' own seeds and no run depends on an earlier one."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", database=None, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
