"""Record a run log in the simulator from a vehicle the station does not know.

The station (model, gains, allocation) is built from ``vehicle``; the simulated plant flies
``true_vehicle`` instead, in a constant current. This is how the identification tests make
a log whose coefficients the fitter is not given (the same as ``rov-station sim --sim-vehicle``).
"""

from __future__ import annotations

from pathlib import Path

from sim.params import VehicleParams
from station.config.station import load_station
from station.runtime import build_station


def record_sim_log(
    out: Path,
    *,
    true_vehicle: VehicleParams,
    mission: str = "identify",
    vehicle: str = "bluerov2_heavy",
    controller: str = "fsmc",
    station: str = "sim",
    current_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
    duration_s: float | None = None,
    seed: int = 0,
    plant: str = "6dof",
) -> Path:
    """Fly ``mission`` in lockstep with the plant ``true_vehicle`` and the station's model from
    ``vehicle``; write the MCAP log to ``out``. Returns ``out``."""
    resolved = load_station(station, vehicle=vehicle, controller=controller, mission=mission)
    assert resolved.mission is not None
    start = resolved.mission.start
    overrides = {
        "seed": seed,
        "plant": plant,
        "current_ned_m_s": list(current_ned_m_s),
        "start_north_m": start.north_m,
        "start_east_m": start.east_m,
        "start_depth_m": start.depth_m,
        "start_heading_deg": start.heading_deg,
    }
    st = build_station(resolved, lockstep=True, log_path=out, driver_overrides=overrides, sim_vehicle=true_vehicle)
    try:
        loop = st.loop
        loop.arm()
        loop.start_mission(resolved.mission)
        loop.run(duration_s if duration_s is not None else resolved.mission.duration_s)
    finally:
        st.close()
    return out
