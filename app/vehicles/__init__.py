"""Vehicles: stored drone profiles (the core's `Vehicle`), referenced by paths and plans."""
