"""The vectorised Monte Carlo runner: N vehicles through the station's own control step.

One tick for all N vehicles at once, no processes:

    sense     sensors and the station estimator's rules, vectorised (station.review.sensing):
              rates, latency, bias, noise and dropouts of the vehicle file's sensors, DVL
              dead reckoning, depth-derivative heave fallback
    reference the mission's shaped reference (station.reference.reference_trajectory)
    control   the station's controller (station.control.make_controller) on (N, 4) arrays,
              plus the station's roll/pitch leveller (station.control.level) when enabled
    allocate  the station's allocator and thruster map (station.runtime.thruster_chain)
    map       normalised commands -> sim.batch.BatchPlant

Where they fit, the plant, the sensing, the controller and the steps from its force to the
commands run as compiled loops (sim.batch_kernel, station.review.sensing_numba,
station.review.batch_law, station.review.batch_chain; numba), which do the station's
operations in its order: the same bits as the numpy path
and the station's own objects (``BatchSettings(compiled_plant=False,
compiled_control=False)``), which stay the reference.

There is no safety supervisor: a row whose control output is not finite latches to neutral
thrust and counts one failsafe event, as the station's supervisor would trip. Each vehicle's
noise comes from its own generator and every step treats each row on its own (the allocator
scales only the rows that need it; the products are row-wise einsums, whose last bit, unlike a
BLAS matmul's, does not depend on the batch's size), so a vehicle gives the same run, to the
last bit, alone or in a batch (tests/station/review/test_review_batch.py). Which vehicle a row
*is* depends on how it was drawn: ``ensemble_cases`` and ``monte_carlo_cases`` draw row i from
streams shared by all n rows, so row i of an n-vehicle draw is another vehicle at another n
(draw the same n and take row i to fly it alone).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from sim import batch_kernel
from sim.batch import BatchPlant, perturbed
from sim.floor import FloorParams
from station.allocation import NULL_BIAS_N
from station.config.controller import ControllerConfig
from station.config.mission import MissionConfig
from station.config.station import load_station_config
from station.control import AxisOutput, AxisReference, AxisState, make_controller, nominal_model
from station.control.level import LevelGains, level_moments
from station.estimator import EstimatorSettings
from station.paths import shipped
from station.reference import ShapingLimits, reference_trajectory
from station.review import batch_chain, batch_law
from station.review.batch_chain import CompiledChain
from station.review.evaluate import RunSignals
from station.review.sensing import BatchSensing
from station.runtime import thruster_chain
from station.thruster_map import DEADBAND_HYSTERESIS_N
from vehicle.params import VehicleParams

Progress = Callable[[int, int], None]


@dataclass(frozen=True, slots=True)
class BatchSettings:
    """How the batch is stepped: control rate (Hz), plant model and physics step (s),
    reference limits (used when the mission has no ``[shaping]``), allocation options, the
    roll/pitch leveller (None: off), the estimator's settings, whether the sensors are
    noisy (False: true values at each sensor's rate and latency, no dropouts), the
    allocator's null-space bias and the thruster map's dead-band hysteresis (N, 0: none),
    an optional floor (sim.floor), and whether the plant and the controller step with their
    compiled kernels (sim.batch_kernel; station.review.sensing_numba, batch_law and
    batch_chain for the sensing, controller, leveller, allocator and thruster map; None:
    wherever they fit, False: the numpy path and the station's own objects; the same bits
    either way)."""

    rate_hz: float = 50.0
    plant: str = "6dof"
    physics_dt_s: float = 0.01
    limits: ShapingLimits = ShapingLimits()
    allocation_weights: tuple[float, ...] | None = None
    allocation_priority: bool = True
    level: LevelGains | None = LevelGains()
    estimator: EstimatorSettings = EstimatorSettings()
    sensor_noise: bool = True
    deadband_hysteresis_n: float = DEADBAND_HYSTERESIS_N
    null_bias_n: float = NULL_BIAS_N
    floor: FloorParams | None = None  # sim.floor: a flat floor under every vehicle (None: none)
    compiled_plant: bool | None = None
    compiled_control: bool | None = None

    @classmethod
    def from_station(cls, station: str = "sim", *, plant: str | None = None) -> BatchSettings:
        """The settings of a station file (``configs/station/<name>.toml``): its rate, its sim
        driver's plant and physics step, its reference limits and allocation options."""
        cfg = load_station_config(shipped("station", station))
        driver = cfg.driver
        weights = cfg.allocation.weights
        return cls(
            rate_hz=cfg.rate_hz,
            plant=plant or str(driver.get("plant", "6dof")),
            physics_dt_s=float(driver.get("physics_dt_s", 0.01)),
            limits=cfg.reference.limits(),
            allocation_weights=None if weights is None else tuple(weights),
            allocation_priority=cfg.allocation.priority,
            level=cfg.level.gains(),
            estimator=cfg.estimator_settings(),
        )

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz


@dataclass(frozen=True, slots=True)
class VehicleCase:
    """One vehicle of a batch: its parameters, a constant NED current (m/s), the seed of
    its sensor-noise stream, and an extra measurement latency (s, on top of the sensors' own:
    everything the controller and leveller see arrives this much later, as the station's
    ``latency`` fault does; rounded to whole control ticks)."""

    params: VehicleParams
    current_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    noise_seed: int = 0
    latency_s: float = 0.0


def nominal_case(params: VehicleParams, *, current_m_s: float = 0.0, seed: int = 0) -> VehicleCase:
    """The nominal vehicle; a current of ``current_m_s`` flowing east (across a north leg)."""
    return VehicleCase(params, (0.0, float(current_m_s), 0.0), seed)


def monte_carlo_cases(params: VehicleParams, runs: int, *, perturb: float, current_m_s: float, seed: int) -> list[VehicleCase]:
    """``runs`` vehicles: mass, added mass and damping each scaled uniformly in
    [1 - perturb, 1 + perturb] (sim.batch.perturbed); a horizontal current of magnitude
    uniform in [0, current_m_s] and uniform direction; an own noise stream each. The same
    seed gives the same vehicles."""
    if runs < 1:
        raise ValueError(f"runs = {runs}: expected at least 1")
    if not (math.isfinite(current_m_s) and current_m_s >= 0.0):
        raise ValueError(f"current = {current_m_s!r} m/s: expected a finite speed >= 0")
    seq = np.random.SeedSequence(seed)
    param_seq, current_seq, noise_seq = seq.spawn(3)
    rng = np.random.default_rng(param_seq)
    crng = np.random.default_rng(current_seq)
    speeds = crng.uniform(0.0, current_m_s, runs)
    angles = crng.uniform(-math.pi, math.pi, runs)
    noise_seeds = noise_seq.generate_state(runs)
    return [
        VehicleCase(
            perturbed(params, rng, perturb),
            (float(speeds[i] * math.cos(angles[i])), float(speeds[i] * math.sin(angles[i])), 0.0),
            int(noise_seeds[i]),
        )
        for i in range(runs)
    ]


@dataclass(frozen=True, slots=True)
class BatchResult:
    """A batch run. t_s (T,); reference (T, 4) arrays; per tick and vehicle: position (T, N, 4)
    true earth-frame [north, east, depth, heading], estimate (T, N, 4) what the controller
    saw, s, k, force (T, N, 4) from the controller, commands and saturated (T, N, n);
    failsafe_events (N,)."""

    t_s: np.ndarray
    reference: AxisReference
    position: np.ndarray
    estimate: np.ndarray
    s: np.ndarray
    k: np.ndarray
    force: np.ndarray
    commands: np.ndarray
    saturated: np.ndarray
    failsafe_events: np.ndarray
    thruster_names: tuple[str, ...]
    attitude: np.ndarray | None = None  # (T, N, 2) true roll and pitch (rad)

    @property
    def size(self) -> int:
        return int(self.position.shape[1])

    def signals(self) -> RunSignals:
        """What the metrics judge: the true position against the reference."""
        return RunSignals(
            self.t_s,
            self.reference.position,
            self.position,
            self.force,
            self.commands,
            self.saturated,
            self.failsafe_events,
            self.attitude,
        )


class MeasurementDelay:
    """Per-vehicle delay line of what the estimator gives the controller: row i sees the
    output of ``round(latency_s[i] * rate_hz)`` ticks ago (the first tick's before that).
    Without latency it passes the arrays through untouched."""

    def __init__(self, latency_s: Sequence[float], rate_hz: float) -> None:
        lat = np.asarray(latency_s, dtype=float)
        if not np.all(np.isfinite(lat) & (lat >= 0.0)):
            raise ValueError(f"latency_s: expected finite latencies >= 0 s, got {latency_s!r}")
        self.lag = np.rint(lat * rate_hz).astype(int)
        self.depth = int(self.lag.max()) + 1 if self.lag.size else 1
        self._ring: list[np.ndarray] | None = None
        self._rows = np.arange(self.lag.size)

    def __call__(self, k: int, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
        if self.depth == 1:
            return arrays
        if self._ring is None:
            self._ring = [np.empty((self.depth, *a.shape)) for a in arrays]
        slot = k % self.depth
        back = (k - np.minimum(self.lag, k)) % self.depth
        out = []
        for ring, a in zip(self._ring, arrays, strict=True):
            ring[slot] = a
            out.append(ring[back, self._rows])
        return tuple(out)


class _Blocks:
    """One controller per block of consecutive rows (each its own gains), stacked."""

    def __init__(self, controllers: Sequence[object], rows: int) -> None:
        self.controllers = list(controllers)
        self.rows = rows

    def update(self, state: AxisState, ref: AxisReference, dt_s: float) -> AxisOutput:
        outs = []
        for i, c in enumerate(self.controllers):
            block = slice(i * self.rows, (i + 1) * self.rows)
            outs.append(
                c.update(  # type: ignore[attr-defined]
                    AxisState(state.position[block], state.velocity[block]),
                    AxisReference(ref.position[block], ref.velocity[block], ref.acceleration[block]),
                    dt_s,
                )
            )
        return AxisOutput(*(np.concatenate([getattr(o, f) for o in outs]) for f in AxisOutput.__slots__))


def _compiled_law(law: object, n: int, compiled: bool | None) -> object:
    """The compiled form of ``law`` (station.review.batch_law) where it fits and ``compiled``
    is not False; ``law`` itself otherwise (True where it does not fit: ValueError)."""
    controllers = law.controllers if isinstance(law, _Blocks) else [law]
    if compiled is False:
        return law
    if all(batch_law.fits(c) for c in controllers):
        return batch_law.CompiledLaw(controllers, n // len(controllers))
    if compiled:
        raise ValueError("compiled_control=True: the compiled law covers SMC and FSMC with sat or sign switching, "
                         "no observer, with numba installed")
    return law


TICK_STEPS = ("sense", "control", "level", "allocate", "map", "record", "plant")
"""The steps of a batch tick that ``run_batch(timings=...)`` times: sensing and the estimator
(with the measurement delay); the reference and the controller; the trip latch and the
leveller; the allocator; the thruster map and setting the plant's commands; recording; the
plant's step. With the compiled thrust chain (station.review.batch_chain) the latch, the
leveller, the allocator and the map are one call, timed as "allocate" ("level" stays 0)."""


class _StepClock:
    """Adds the wall time since the previous mark to ``timings[step]`` (s); a no-op for None."""

    def __init__(self, timings: dict[str, float] | None) -> None:
        self._timings = timings
        self._last = 0.0
        if timings is not None:
            for step in TICK_STEPS:
                timings.setdefault(step, 0.0)

    def start(self) -> None:
        if self._timings is not None:
            self._last = time.perf_counter()

    def lap(self, step: str) -> None:
        if self._timings is not None:
            now = time.perf_counter()
            self._timings[step] += now - self._last
            self._last = now


def mission_reference(
    mission: MissionConfig, settings: BatchSettings, duration_s: float | None = None
) -> tuple[np.ndarray, AxisReference]:
    """The shaped reference of ``mission`` at the batch's rate: mission [shaping] if it has
    one, else the settings' limits (as station.runtime chooses)."""
    shaping = getattr(mission, "shaping", None)
    limits = shaping.limits() if shaping is not None else settings.limits
    return reference_trajectory(mission, settings.dt_s, duration_s, limits)


def run_batch(
    mission: MissionConfig,
    controller: ControllerConfig | Sequence[ControllerConfig],
    cases: Sequence[VehicleCase],
    settings: BatchSettings = BatchSettings(),
    *,
    nominal: VehicleParams | None = None,
    duration_s: float | None = None,
    progress: Progress | None = None,
    timings: dict[str, float] | None = None,
) -> BatchResult:
    """Fly ``mission`` with every vehicle of ``cases`` as one batch.

    ``controller`` is one configuration for every vehicle, or a sequence of M configurations
    for M equal blocks of consecutive vehicles (the tuning search: one block per candidate).
    Every controller, the allocator and the thruster map are built on ``nominal`` (default:
    the first case's parameters): the Monte Carlo perturbs the plant, never the controller's
    knowledge of it; the plant may be another vehicle file altogether (``--sim-vehicle``) with
    as many thrusters. The sensors are the flown vehicle's (the first case's). Recorded
    arrays are float32 (1,000 vehicles x 3,000 ticks fit in memory); the computation is
    float64.

    ``timings``: when given, the wall time (s) of each step of the tick, summed over the run,
    is added to it under the keys of :data:`TICK_STEPS` (the bench's split of a tick).
    """
    cases = list(cases)
    if not cases:
        raise ValueError("cases is empty: expected at least one vehicle")
    n = len(cases)
    nominal = cases[0].params if nominal is None else nominal
    if nominal.n_thrusters != cases[0].params.n_thrusters:
        raise ValueError(
            f"station vehicle {nominal.name} has {nominal.n_thrusters} thrusters, the simulated "
            f"{cases[0].params.name} {cases[0].params.n_thrusters}: expected the same number"
        )
    model = nominal_model(nominal)
    if isinstance(controller, Sequence):
        if not controller or n % len(controller):
            raise ValueError(
                f"{len(controller)} controller configurations for {n} vehicles: expected one per vehicle or one "
                "per equal block of consecutive vehicles"
            )
        law: object = _Blocks([make_controller(c, model) for c in controller], n // len(controller))
    else:
        law = make_controller(controller, model)
    law = _compiled_law(law, n, settings.compiled_control)

    dt = settings.dt_s
    t_s, ref = mission_reference(mission, settings, duration_s)
    steps = t_s.shape[0]
    start = np.asarray(mission.start.as_array(), dtype=float)
    start_eta = np.array([start[0], start[1], start[2], 0.0, 0.0, start[3]])
    plant = BatchPlant(
        [c.params for c in cases],
        currents_ned_m_s=np.array([c.current_ned_m_s for c in cases]),
        physics_dt_s=settings.physics_dt_s,
        model=settings.plant,  # type: ignore[arg-type]
        initial_eta=start_eta,
        floor=settings.floor,
        compiled=settings.compiled_plant,
    )
    thruster_map, allocator = thruster_chain(
        nominal,
        weights=None if settings.allocation_weights is None else list(settings.allocation_weights),
        priority=settings.allocation_priority,
        hysteresis_n=settings.deadband_hysteresis_n,
        null_bias_n=settings.null_bias_n,
    )
    sensing = BatchSensing(
        cases[0].params.sensors,  # the flown vehicle's sensors; the estimator's rules are the station's
        settings.estimator,
        [c.noise_seed for c in cases],
        rate_hz=settings.rate_hz,
        steps=steps,
        start_eta=start_eta,
        noise=settings.sensor_noise,
        compiled=settings.compiled_control is not False and batch_kernel.AVAILABLE,
    )

    chain = (
        CompiledChain(allocator, thruster_map, settings.level)
        if settings.compiled_control is not False and batch_chain.fits(allocator, thruster_map)
        else None
    )
    if settings.compiled_control and chain is None:
        raise ValueError("compiled_control=True: the compiled thrust chain needs a map without hysteresis and numba")
    delay = MeasurementDelay([c.latency_s for c in cases], settings.rate_hz)
    n_thr = nominal.n_thrusters
    rec = {name: np.empty((steps, n, 4), np.float32) for name in ("position", "estimate", "s", "k", "force")}
    commands_rec = np.empty((steps, n, n_thr), np.float32)
    attitude_rec = np.empty((steps, n, 2), np.float32)
    saturated_rec = np.empty((steps, n, n_thr), dtype=bool)
    tripped = np.zeros(n, dtype=bool)
    tau = np.zeros((n, 6))
    clock = _StepClock(timings)
    with np.errstate(all="ignore"):
        for k in range(steps):
            clock.start()
            eta, nu = plant.eta, plant.nu
            estimate, velocity, attitude = delay(k, *sensing.update(k, eta, nu))
            clock.lap("sense")
            reference = AxisReference(
                np.broadcast_to(ref.position[k], (n, 4)),
                np.broadcast_to(ref.velocity[k], (n, 4)),
                np.broadcast_to(ref.acceleration[k], (n, 4)),
            )
            out = law.update(AxisState(estimate, velocity), reference, dt)  # type: ignore[attr-defined]
            clock.lap("control")
            if chain is not None:  # latch, leveller, allocator and map in one compiled call
                force, commands, saturated = chain.step(out.force, attitude, tripped)
                clock.lap("allocate")
            else:
                force = out.force
                tripped |= ~np.isfinite(force).all(axis=-1)
                force = np.where(tripped[:, None], 0.0, force)
                tau[:, 0], tau[:, 1], tau[:, 2], tau[:, 5] = force[:, 0], force[:, 1], force[:, 2], force[:, 3]
                if settings.level is not None:
                    k_level, m_level = level_moments(settings.level, *attitude.T)
                    tau[:, 3] = np.where(tripped, 0.0, k_level)
                    tau[:, 4] = np.where(tripped, 0.0, m_level)
                clock.lap("level")
                alloc = allocator.allocate(tau)
                clock.lap("allocate")
                commands = thruster_map.normalised(alloc.thrust_n)
                if tripped.any():  # a tripped row is neutral (no null-space bias either)
                    commands = np.where(tripped[:, None], 0.0, commands)
                saturated = alloc.saturated
            plant.set_commands(commands)
            clock.lap("map")

            rec["position"][k] = np.stack((eta[:, 0], eta[:, 1], eta[:, 2], eta[:, 5]), axis=-1)
            attitude_rec[k] = eta[:, 3:5]
            rec["estimate"][k] = estimate
            rec["s"][k] = out.s
            rec["k"][k] = out.k
            rec["force"][k] = force
            commands_rec[k] = commands
            saturated_rec[k] = saturated
            clock.lap("record")
            plant.step(dt)
            clock.lap("plant")
            if progress is not None:
                progress(k + 1, steps)
    return BatchResult(
        t_s=t_s,
        reference=ref,
        commands=commands_rec,
        saturated=saturated_rec,
        failsafe_events=tripped.astype(float),
        thruster_names=tuple(t.name for t in nominal.thrusters),
        attitude=attitude_rec,
        **rec,
    )
