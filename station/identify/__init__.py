"""System identification from the station's logs: a vehicle file fitted to what the ROV did.

Modules, one job each: data (what a log holds), tlog (MAVLink telemetry logs), signals
(grid, gaps, derivatives), thrust (commands -> wrench), prepare (per-axis signals), fit
(least squares, intervals, current, thruster lag), replay (validation), vehicle_file (the
TOML), report (identify.md), pipeline (all of it), record (sim logs from a hidden vehicle),
tune (ensemble gains around the identified vehicle).
"""
