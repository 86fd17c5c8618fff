"""Paths: one planned leg between two positions in a city."""
