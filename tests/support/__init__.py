"""Helpers shared by tests: reading the real city files in ../shared/data."""
