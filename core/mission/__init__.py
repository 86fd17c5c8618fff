"""Missions an autopilot flies: a planned route thinned to few waypoints that still pass the
independent verifier (`thinning`), and the take-off, waypoint, release and landing items of a
trip (`items`). Pure computation in local metres; the file formats live in `app.missions`."""
