"""Schemas and helpers shared by the domains: GeoJSON positions and pagination."""
