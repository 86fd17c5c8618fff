"""Missions an autopilot loads: a plan's trips or a single path as QGroundControl `.plan`,
MAVLink `QGC WPL 110` text or KML, thinned and verified by `core.mission`."""
