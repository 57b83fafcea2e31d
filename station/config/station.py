"""Station files (``configs/station/*.toml``): which vehicle, controller and driver, at what
rate, with which safety limits. Loading one resolves and validates everything it names
(vehicle, controller, mission, driver settings) before anything moves."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, field_validator

from drivers.fault_plan import FaultPlan
from station.config.base import ConfigError, ConfigModel, errors_from_validation, read_toml, validate_data
from station.config.shaping import ShapingSection
from station.control.level import LevelGains
from station.estimator import EstimatorSettings
from station.outcomes import (
    AttitudeLimit,
    DepthLimit,
    OscillationLimit,
    OutcomeSettings,
    SaturationLimit,
    SpinLimit,
    TrackingLimit,
)
from station.paths import config_dir, shipped
from station.sensor_checks import SensorCheckSettings

HERE_KEYS = ("vehicle", "controller", "mission")
# the command-line option that sets each top-level key (for errors that name what was typed)
OPTION_NAMES = {"vehicle": "--vehicle", "controller": "--controller", "mission": "--mission", "rate_hz": "--rate",
                "faults": "--faults"}


OutcomeAction = Literal["neutral", "hold_depth", "surface", "warn", "off"]


class AttitudeOutcome(ConfigModel):
    """[safety.attitude]: roll or pitch beyond limit_deg for duration_s."""

    limit_deg: float = Field(default=35.0, gt=0.0, le=180.0)
    duration_s: float = Field(default=0.3, ge=0.0, le=60.0)
    action: OutcomeAction = "neutral"


class SpinOutcome(ConfigModel):
    """[safety.spin]: heading rate beyond limit_deg_s for duration_s."""

    limit_deg_s: float = Field(default=120.0, gt=0.0, le=3600.0)
    duration_s: float = Field(default=1.0, ge=0.0, le=60.0)
    action: OutcomeAction = "neutral"


class DepthOutcome(ConfigModel):
    """[safety.depth]: deeper than max_m, or within floor_margin_m of floor_m (the bottom, when
    known), for duration_s."""

    max_m: float = Field(default=5.0, gt=0.0, le=1000.0)  # a pool; set it for open water
    floor_m: float | None = Field(default=None, gt=0.0, le=1000.0)
    floor_margin_m: float = Field(default=0.3, ge=0.0, le=100.0)
    duration_s: float = Field(default=0.2, ge=0.0, le=60.0)
    action: OutcomeAction = "surface"


class TrackingOutcome(ConfigModel):
    """[safety.tracking]: a position error beyond its limit for duration_s (body frame)."""

    surge_m: float = Field(default=3.0, gt=0.0)
    sway_m: float = Field(default=3.0, gt=0.0)
    heave_m: float = Field(default=1.0, gt=0.0)
    yaw_deg: float = Field(default=90.0, gt=0.0, le=180.0)
    duration_s: float = Field(default=5.0, ge=0.0, le=600.0)
    action: OutcomeAction = "hold_depth"


class OscillationOutcome(ConfigModel):
    """[safety.oscillation]: a limit cycle: over window_s an axis's error (surge, sway, heave,
    yaw) or the roll or pitch angle spans more than its peak-to-peak limit and crosses zero
    (hysteresis: a quarter of the limit) at least min_crossings times."""

    surge_m: float = Field(default=1.0, gt=0.0)
    sway_m: float = Field(default=1.0, gt=0.0)
    heave_m: float = Field(default=1.5, gt=0.0)
    yaw_deg: float = Field(default=30.0, gt=0.0, le=360.0)
    roll_deg: float = Field(default=40.0, gt=0.0, le=360.0)
    pitch_deg: float = Field(default=40.0, gt=0.0, le=360.0)
    window_s: float = Field(default=10.0, gt=0.0, le=600.0)
    min_crossings: int = Field(default=3, ge=2, le=1000)
    action: OutcomeAction = "neutral"


class SaturationOutcome(ConfigModel):
    """[safety.saturation]: a thruster saturated in more than share of the ticks of window_s."""

    share: float = Field(default=0.5, gt=0.0, le=1.0)
    window_s: float = Field(default=5.0, gt=0.0, le=600.0)
    action: OutcomeAction = "neutral"


class SensorChecksSection(ConfigModel):
    """[safety.sensors]: plausibility of each sample (station/sensor_checks.py). A step beyond
    what the vehicle can do (max rate times the time since the last accepted sample, plus a
    tolerance for the sensor's noise) is rejected and the last good sample held; rejected for
    persist_s in a row, or a value repeated bit for bit for frozen_s (and frozen_min_samples
    samples) while the station's force on that axis is at least frozen_min_force_n (depth: Z;
    DVL: X or Y) or frozen_min_moment_n_m (heading: N): a failsafe cause. frozen_s = 0 turns the frozen check off,
    enabled = false all of them."""

    enabled: bool = True
    max_depth_rate_m_s: float = Field(default=2.0, gt=0.0, le=100.0)
    depth_tolerance_m: float = Field(default=0.05, ge=0.0, le=100.0)
    max_yaw_rate_deg_s: float = Field(default=120.0, gt=0.0, le=3600.0)
    # the gyro's yaw rate x 1.25 widens the heading band up to this (docs/safety.md)
    max_spin_rate_deg_s: float = Field(default=360.0, gt=0.0, le=3600.0)
    heading_tolerance_deg: float = Field(default=3.0, ge=0.0, le=180.0)
    max_acceleration_m_s2: float = Field(default=5.0, gt=0.0, le=1000.0)
    dvl_tolerance_m_s: float = Field(default=0.1, ge=0.0, le=100.0)
    persist_s: float = Field(default=0.2, gt=0.0, le=60.0)
    frozen_s: float = Field(default=2.0, ge=0.0, le=600.0)
    frozen_min_samples: int = Field(default=5, ge=2, le=100000)
    frozen_min_force_n: float = Field(default=10.0, ge=0.0, le=10000.0)
    frozen_min_moment_n_m: float = Field(default=2.0, ge=0.0, le=10000.0)

    def settings(self) -> SensorCheckSettings:
        return SensorCheckSettings(**self.model_dump())


class SafetySection(ConfigModel):
    failsafe_action: Literal["neutral", "hold_depth", "surface"] = "hold_depth"
    depth_stale_s: float = Field(default=0.5, gt=0.0, le=60.0)
    attitude_stale_s: float = Field(default=0.5, gt=0.0, le=60.0)
    dvl_stale_s: float = Field(default=1.0, gt=0.0, le=600.0)
    require_dvl: bool = False
    max_consecutive_overruns: int = Field(default=25, ge=1)
    # an arm waits this long for the pre-arm check (link, status, stream rates, fresh finite
    # signals, the driver's arm blockers) and is then refused, naming each unmet condition
    arm_wait_s: float = Field(default=5.0, ge=0.0, le=120.0)
    # spikes, jumps and frozen values of depth, heading and DVL (station/sensor_checks.py)
    sensors: SensorChecksSection = SensorChecksSection()
    # outcome failsafes (station/outcomes.py): what the vehicle does, each with its own action
    attitude: AttitudeOutcome = AttitudeOutcome()
    spin: SpinOutcome = SpinOutcome()
    depth: DepthOutcome = DepthOutcome()
    tracking: TrackingOutcome = TrackingOutcome()
    oscillation: OscillationOutcome = OscillationOutcome()
    saturation: SaturationOutcome = SaturationOutcome()

    def outcome_settings(self) -> OutcomeSettings:
        """The outcome monitors' settings (station/outcomes.py)."""
        a, sp, d, t, o, sat = self.attitude, self.spin, self.depth, self.tracking, self.oscillation, self.saturation
        return OutcomeSettings(
            attitude=AttitudeLimit(a.limit_deg, a.duration_s, a.action),
            spin=SpinLimit(sp.limit_deg_s, sp.duration_s, sp.action),
            depth=DepthLimit(d.max_m, d.floor_m, d.floor_margin_m, d.duration_s, d.action),
            tracking=TrackingLimit((t.surge_m, t.sway_m, t.heave_m, t.yaw_deg), t.duration_s, t.action),
            oscillation=OscillationLimit((o.surge_m, o.sway_m, o.heave_m, o.yaw_deg, o.roll_deg, o.pitch_deg),
                                         o.window_s, o.min_crossings, o.action),
            saturation=SaturationLimit(sat.share, sat.window_s, sat.action),
        )


class EstimatorSection(ConfigModel):
    depth_rate_cutoff_hz: float = Field(default=2.0, gt=0.0, le=100.0)
    velocity_decay_s: float = Field(default=1.0, gt=0.0)


class AllocationSection(ConfigModel):
    priority: bool = True  # heave and yaw first, then surge and sway with what is left
    weights: list[float] | None = None  # per thruster, > 0; higher costs more


class LevelSection(ConfigModel):
    """Roll/pitch levelling (station/control/level.py); off leaves them to the hull."""

    enabled: bool = True
    roll_kp: float = Field(default=6.0, ge=0.0)
    roll_kd: float = Field(default=2.0, ge=0.0)
    pitch_kp: float = Field(default=6.0, ge=0.0)
    pitch_kd: float = Field(default=2.0, ge=0.0)
    moment_limit_n_m: float = Field(default=15.0, gt=0.0)

    def gains(self) -> LevelGains | None:
        """The leveller's gains, or None when levelling is off."""
        if not self.enabled:
            return None
        return LevelGains(roll_kp=self.roll_kp, roll_kd=self.roll_kd, pitch_kp=self.pitch_kp,
                          pitch_kd=self.pitch_kd, moment_limit_n_m=self.moment_limit_n_m)


class LogSection(ConfigModel):
    dir: str = "runs"
    queue_size: int = Field(default=16384, ge=64)
    flush_interval_s: float = Field(default=0.5, gt=0.0, le=1.0)
    enabled: bool = True


class StationConfig(ConfigModel):
    rate_hz: float = Field(50.0, ge=1.0, le=1000.0)
    vehicle: str = "bluerov2_heavy"
    controller: str = "fsmc"
    mission: str | None = None
    # required: an empty file must not quietly mean "the simulator" (name = sim | mavlink | socketcan)
    driver: dict[str, Any] = Field(default_factory=dict)
    reference: ShapingSection = ShapingSection()
    safety: SafetySection = SafetySection()
    estimator: EstimatorSection = EstimatorSection()
    allocation: AllocationSection = AllocationSection()
    level: LevelSection = LevelSection()
    log: LogSection = LogSection()
    faults: FaultPlan | None = None  # injected between the station and the driver (drivers/faults.py)

    @field_validator("driver")
    @classmethod
    def _names_its_driver(cls, value: dict[str, Any]) -> dict[str, Any]:
        if not value:
            raise ValueError("expected a [driver] table with name = \"sim\", \"mavlink\" or \"socketcan\" "
                             "(a station file names the vehicle link it drives)")
        return value

    def estimator_settings(self) -> EstimatorSettings:
        """The estimator's limits: staleness from [safety], filters from [estimator]."""
        return EstimatorSettings(
            depth_stale_s=self.safety.depth_stale_s,
            attitude_stale_s=self.safety.attitude_stale_s,
            dvl_stale_s=self.safety.dvl_stale_s,
            depth_rate_cutoff_hz=self.estimator.depth_rate_cutoff_hz,
            velocity_decay_s=self.estimator.velocity_decay_s,
            checks=self.safety.sensors.settings(),
        )


@dataclass(frozen=True)
class ResolvedStation:
    """A station file with everything it names loaded and validated."""

    config: StationConfig
    path: Path | None
    vehicle: Any  # station.config.vehicle.VehicleConfig
    vehicle_path: Path
    controller: Any  # station.config.controller.ControllerConfig
    controller_path: Path
    mission: Any | None  # station.config.mission.MissionConfig
    mission_path: Path | None
    driver_name: str
    driver_settings: dict[str, Any] = field(default_factory=dict)

    @property
    def source_files(self) -> list[Path]:
        files = [self.path, self.vehicle_path, self.controller_path, self.mission_path]
        return [p for p in files if p is not None]


DRIVER_FILE_KEYS = ("dbc", "signing_key_file")


def _looks_like_path(value: str) -> bool:
    return bool(Path(value).suffix) or "/" in value


def _relative_to(base: Path | None, kind: str, value: str) -> Path:
    """Resolve a name (shipped config) or a path relative to the station file."""
    candidate = Path(value)
    if base is not None and not candidate.is_absolute() and (candidate.suffix or len(candidate.parts) > 1):
        return base.parent / candidate
    return shipped(kind, value)


def resolve_station(config: StationConfig, path: Path | None = None) -> ResolvedStation:
    """Load the vehicle, controller, mission and driver settings a station config names."""
    from drivers import UnknownDriverError, driver_class
    from station.config.controller import load_controller
    from station.config.mission import load_mission
    from station.config.vehicle import load_vehicle

    where = path if path is not None else Path("<station>")

    def named(key: str, kind: str, value: str) -> Path:
        target = _relative_to(path, kind, value)
        if not target.is_file():
            shipped_names = sorted(p.stem for p in (config_dir() / kind).glob("*.toml"))
            raise ConfigError(where, [(key, value, f"{target} does not exist; expected a file or one "
                                                   f"of the shipped names: {', '.join(shipped_names)}")])
        return target

    vehicle_path = named("vehicle", "vehicles", config.vehicle)
    vehicle = load_vehicle(vehicle_path)
    controller_path = named("controller", "controllers", config.controller)
    controller = load_controller(controller_path)
    mission_path = None if config.mission is None else named("mission", "missions", config.mission)
    mission = None if mission_path is None else load_mission(mission_path)

    settings = dict(config.driver)
    name = settings.pop("name", None)
    for key in DRIVER_FILE_KEYS:  # files a driver reads, relative to the station file like the rest
        value = settings.get(key)
        if isinstance(value, str) and path is not None and _looks_like_path(value):
            settings[key] = str((path.parent / value) if not Path(value).is_absolute() else Path(value))
    if not isinstance(name, str):
        raise ConfigError(where, [("driver.name", name, "expected a driver name: sim, mavlink or socketcan")])
    try:
        cls = driver_class(name)
    except UnknownDriverError as exc:
        raise ConfigError(where, [("driver.name", name, str(exc))]) from None
    settings_model = getattr(cls, "Settings", None)
    if settings_model is not None:
        try:
            settings_model.model_validate(settings)
        except ValidationError as exc:
            problems = [(f"driver.{k}" if k else "driver", v, e) for k, v, e in errors_from_validation(settings, exc)]
            raise ConfigError(where, problems) from None
    n_thrusters = len(vehicle.to_params().thrusters)
    weights = config.allocation.weights
    if weights is not None and len(weights) != n_thrusters:
        raise ConfigError(
            where,
            [("allocation.weights", weights, f"expected {n_thrusters} weights, one per thruster of the vehicle")],
        )
    if weights is not None and any(w <= 0 for w in weights):
        raise ConfigError(where, [("allocation.weights", weights, "expected every weight > 0")])
    return ResolvedStation(
        config=config,
        path=path,
        vehicle=vehicle,
        vehicle_path=vehicle_path,
        controller=controller,
        controller_path=controller_path,
        mission=mission,
        mission_path=mission_path,
        driver_name=name,
        driver_settings=settings,
    )


def load_station_config(path: str | Path) -> StationConfig:
    path = Path(shipped("station", path))
    return validate_data(StationConfig, read_toml(path), path)


def load_station(path: str | Path, **overrides: Any) -> ResolvedStation:
    """Read a station file, apply top-level ``overrides`` (CLI options), resolve it all."""
    path = Path(shipped("station", path))
    data = read_toml(path)
    typed: dict[str, str] = {}
    for key, value in overrides.items():
        if value is None:
            continue
        if key in HERE_KEYS and (Path(str(value)).exists() or _looks_like_path(str(value))):
            value = str(Path(str(value)).resolve())  # a path typed on the command line: from the cwd
        data[key] = value
        typed[key] = OPTION_NAMES.get(key, f"--{key.replace('_', '-')}")
    try:
        return resolve_station(validate_data(StationConfig, data, path), path)
    except ConfigError as exc:
        if typed and exc.path == path:  # a value typed on the command line is not the file's fault
            raise exc.from_options(typed) from None
        raise
