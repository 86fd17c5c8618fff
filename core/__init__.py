"""The planning core: pure computation on dataclasses and numpy arrays.

No web framework, database, settings or file I/O lives here (a test enforces it). Every planner
call takes an explicit time budget.
"""
