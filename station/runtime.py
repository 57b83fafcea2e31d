"""Wiring: build a ControlLoop, its driver, clock and log from a resolved station config.

This is the only module that knows every part; the parts know only their neighbours.
"""

from __future__ import annotations

import gc
import json
import math
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drivers import create_driver
from drivers.faults import with_faults
from station.allocation import NULL_BIAS_N, Allocator
from station.clock import LockstepClock, RealClock
from station.config.station import ResolvedStation
from station.control import make_controller, nominal_model
from station.estimator import Estimator
from station.loop import ControlLoop
from station.outcomes import OutcomeMonitor
from station.plant import check_flyable
from station.reference import ReferenceShaper
from station.safety import FailsafeAction, SafetySettings, Supervisor
from station.telemetry import TickLogger
from station.thruster_map import DEADBAND_HYSTERESIS_N, ThrusterMap
from vehicle.params import VehicleParams

# The 4-DOF law commands surge, sway and heave forces and a yaw moment; the leveller adds
# roll and pitch moments (K, M) and allocation solves all six rows, because horizontal
# thrust below the centre and the Munk moment pitch and roll the vehicle more than the hull's
# small restoring moment can hold (measured: with four rows and K = M = 0 a pool_box mission
# rolls the Heavy over). Heave, yaw and levelling come first when saturated.
ALLOCATED_DOF = (True, True, True, True, True, True)
PRIORITY = (("z", "n"), ("x", "y"))


@dataclass
class Station:
    """A built station: the loop and what it owns."""

    loop: ControlLoop
    resolved: ResolvedStation
    log: Any | None
    log_path: Path | None
    lockstep: bool

    log_removed: bool = False  # the log of a station that never ticked is deleted at close
    gc_frozen: bool = False  # real time: the start-up's objects are out of the collector's reach (freeze_startup)

    def close(self) -> None:
        """Neutral, disarm, close the driver and the log. Safe to call more than once.
        A log with no tick in it (stopped before the first tick) is removed."""
        if self.gc_frozen:
            gc.unfreeze()  # back to the oldest generation: collected as before from now on
            self.gc_frozen = False
        try:
            self.loop.shutdown()
        finally:
            try:
                self.loop.driver.close()
            finally:
                if self.log is not None:
                    self.log.close()
                    if (self.loop.stats.ticks == 0 and self.log_path is not None and not self.log_removed
                            and self.log_path.is_file()):  # never a device such as /dev/full
                        self.log_path.unlink(missing_ok=True)
                        self.log_removed = True


def thruster_chain(
    params: VehicleParams,
    *,
    weights: list[float] | None = None,
    priority: bool = True,
    hysteresis_n: float = DEADBAND_HYSTERESIS_N,
    null_bias_n: float = NULL_BIAS_N,
) -> tuple[ThrusterMap, Allocator]:
    """The thruster map and the allocator of a vehicle, as the station uses them: all six
    rows allocated, heave/yaw/levelling first when saturated, limits from the thrust curve,
    a null-space bias of ``null_bias_n`` N per thruster (station.allocation) and dead-band
    hysteresis of ``hysteresis_n`` N (station.thruster_map): together they keep the thrusters
    from flipping across the dead band while holding."""
    thruster_map = ThrusterMap(
        params.thrust_curve, [t.reversed for t in params.thrusters], hysteresis_n=hysteresis_n
    )
    f_min, f_max = thruster_map.thrust_limits()
    allocator = Allocator(
        params.allocation_array(),
        f_min,
        f_max,
        weights=weights,
        dof_mask=ALLOCATED_DOF,
        priority=PRIORITY if priority else None,
        null_bias_n=null_bias_n,
    )
    return thruster_map, allocator


def _versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for dist in ("rov-station", "numpy", "pymavlink", "python-can", "cantools", "mcap", "foxglove-sdk", "pydantic"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def build_station(
    resolved: ResolvedStation,
    *,
    lockstep: bool,
    log_path: Path | None = None,
    driver_overrides: dict[str, Any] | None = None,
    sim_vehicle: VehicleParams | None = None,
    mirror: Any | None = None,
) -> Station:
    """Everything the loop needs, from validated configuration. Nothing moves yet: the
    driver is open (telemetry flows) but disarmed.

    ``sim_vehicle`` (sim driver only): the vehicle the simulator flies instead of the
    station's file (``--sim-vehicle``); the nominal model, gains, allocation and thruster
    map still come from the station's vehicle file (station.plant).
    ``mirror``: a second sink for the log's channels and messages (the live server's
    station.live.server.LiveSink)."""
    cfg = resolved.config
    params = resolved.vehicle.to_params()
    if sim_vehicle is not None:
        if resolved.driver_name != "sim":
            raise ValueError(f"--sim-vehicle: driver {resolved.driver_name!r} is a real vehicle: only the sim driver flies one")
        check_flyable(params, sim_vehicle)
    settings = dict(resolved.driver_settings)
    if resolved.driver_name == "sim":
        settings["lockstep"] = lockstep
    elif lockstep:
        raise ValueError(f"driver {resolved.driver_name!r} talks to a real vehicle: it cannot run in lockstep")
    settings.update(driver_overrides or {})

    clock = LockstepClock() if lockstep else RealClock()
    flown = params if sim_vehicle is None else sim_vehicle
    driver = with_faults(create_driver(resolved.driver_name, settings, vehicle=flown, now=clock.now), cfg.faults)
    if isinstance(clock, LockstepClock):
        clock.bind(driver.advance_to)  # type: ignore[attr-defined]  # lockstep is refused above for all but the sim driver

    thruster_map, allocator = thruster_chain(params, weights=cfg.allocation.weights, priority=cfg.allocation.priority)
    controller = make_controller(resolved.controller, nominal_model(params))
    limits = (resolved.mission.shaping if resolved.mission and resolved.mission.shaping else cfg.reference).limits()
    start = resolved.mission.start.as_array() if resolved.mission else (0.0, 0.0, 0.0, 0.0)
    safety = cfg.safety
    estimator = Estimator(
        cfg.estimator_settings(),
        start_north_m=start[0],
        start_east_m=start[1],
    )
    supervisor = Supervisor(
        SafetySettings(
            failsafe_action=FailsafeAction(safety.failsafe_action),
            require_dvl=safety.require_dvl,
            max_consecutive_overruns=safety.max_consecutive_overruns,
            arm_wait_s=safety.arm_wait_s,
        )
    )

    # The link first, the log after: a run whose inputs are bad or whose vehicle cannot be
    # reached leaves no log file behind (a log exists only for a station that can tick).
    driver.open()
    run_log = None
    try:
        tick_logger = None
        if log_path is not None and cfg.log.enabled:
            from station.logging.writer import RunLog

            # Lockstep has no deadline: the tick writes the log itself (no writer thread to
            # take turns with at the GIL; a writer process measured no cheaper there). Real
            # time: the tick encodes its record after its compute and a writer process writes
            # the file: no thread takes the GIL from the tick and no chunk is compressed in its
            # process to make a tick late (docs/bench.md, "Log writer and lateness"). The live
            # view's mirror needs the writer thread.
            log = RunLog(log_path, queue_size=cfg.log.queue_size, flush_interval_s=cfg.log.flush_interval_s,
                         overwrite=True, mirror=mirror, synchronous=lockstep and mirror is None,
                         process=not lockstep and mirror is None)
            log.start()
            run_log = log  # started: closed below if what follows fails
            t0_ns = time.time_ns()
            tick_logger = TickLogger(run_log, [t.name for t in params.thrusters], resolved.controller.kind, t0_ns,
                                     lossless=lockstep)
            _write_run_metadata(run_log, resolved, lockstep, t0_ns,
                                None if sim_vehicle is None else sim_vehicle.name)
            # channels, metadata and attachments written now, not in the first tick (a process
            # log's first pump took 0.7 ms of the 2 ms period at 500 Hz)
            run_log.pump()

        loop = ControlLoop(
            driver=driver,
            clock=clock,
            estimator=estimator,
            shaper=ReferenceShaper(start, limits),
            controller=controller,
            allocator=allocator,
            thruster_map=thruster_map,
            supervisor=supervisor,
            rate_hz=cfg.rate_hz,
            logger=tick_logger,
            controller_name=resolved.controller.kind,
            level_gains=cfg.level.gains(),
            outcomes=OutcomeMonitor(safety.outcome_settings(), 1.0 / cfg.rate_hz),
        )
        loop.controller_config = resolved.controller
    except BaseException:
        # nothing may be left open by a station that was never returned: the driver closed
        # (neutral, disarmed), a started log finished and kept (what it holds says how far
        # the start got); the error goes on
        try:
            driver.close()
        finally:
            if run_log is not None:
                run_log.close()
        raise
    station = Station(loop=loop, resolved=resolved, log=run_log, log_path=log_path, lockstep=lockstep)
    if not lockstep:
        freeze_startup(station)
    return station


def freeze_startup(station: Station) -> None:
    """Real time: every object the start-up made goes to the collector's permanent generation
    (gc.freeze) until the station closes. A full collection of the ~54,000 objects a started
    station holds took 12 ms on this machine, six periods at 500 Hz, whenever the collector's
    rules chose one; after the freeze it has only what came later to look at (0.0 ms)."""
    gc.freeze()
    station.gc_frozen = True


def _write_run_metadata(
    run_log: Any, resolved: ResolvedStation, lockstep: bool, t0_ns: int, sim_vehicle: str | None = None
) -> None:
    cfg = resolved.config
    run_log.add_metadata("run", {
        "start_time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t0_ns / 1e9)),
        "start_time_ns": str(t0_ns),
        "clock": "lockstep" if lockstep else "realtime",
        "rate_hz": str(cfg.rate_hz),
        "driver": resolved.driver_name,
        "vehicle": resolved.vehicle.name if hasattr(resolved.vehicle, "name") else str(resolved.vehicle_path),
        "controller": resolved.controller.kind,
        "mission": resolved.mission.name if resolved.mission else "",
        "sim_vehicle": sim_vehicle or "",
        "host": platform.node(),
    })
    run_log.add_metadata("versions", _versions())
    run_log.add_metadata("config", {
        "station": cfg.model_dump_json(),
        "vehicle": resolved.vehicle.model_dump_json(),
        "controller": resolved.controller.model_dump_json(),
        "mission": resolved.mission.model_dump_json() if resolved.mission else "",
        "driver_settings": json.dumps(resolved.driver_settings, default=str),
    })
    for path in resolved.source_files:
        try:
            data = Path(path).read_bytes()
        except OSError:
            continue
        run_log.add_attachment(Path(path).name, "application/toml", data, t0_ns)


def rms(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan
