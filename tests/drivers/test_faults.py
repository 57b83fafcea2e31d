"""Fault injection (drivers/faults.py) through the station as it is built from a station file
with a ``[faults]`` section: each fault of the table in docs/safety.md, what the station
detects and which failsafe it reaches; the plan's schedule and its errors; ``--faults F.toml``
on the command line."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from drivers.fault_plan import FaultPlan, FaultSpec
from drivers.faults import FaultyDriver
from drivers.messages import DriverError, Health, Measurement, ThrusterCommands
from station.config.base import ConfigError
from station.config.faults import load_faults
from station.config.station import load_station
from station.logging.reader import read_run
from station.paths import config_dir
from station.runtime import build_station
from station.safety import SafetyState

EXE = shutil.which("rov-station") or str(Path(sys.executable).parent / "rov-station")
FAULT_AT_S = 4.0
WARMUP_S = 1.5


def station_file(tmp_path: Path, faults: str, safety: str = "") -> Path:
    """The shipped sim station with a [faults] section (and [safety] lines) added."""
    text = (config_dir() / "station" / "sim.toml").read_text()
    if safety:
        text = text.replace("[safety]\n", f"[safety]\n{safety}\n", 1)
    path = tmp_path / "station.toml"
    path.write_text(text + "\n" + faults)
    return path


def fly(path: Path, seconds: float, log_path: Path | None = None, mission: str = "paper_yaw"):
    """Arm, fly ``mission`` in lockstep for ``seconds``; every tick's result, the station."""
    resolved = load_station(path, mission=mission)
    st = build_station(resolved, lockstep=True, log_path=log_path, driver_overrides={"start_depth_m": 1.0})
    results = []
    causes: list[str] = []

    def on_tick(r):
        results.append(r)
        if r.safety_state == SafetyState.FAILSAFE:
            causes.extend(c for c in st.loop.supervisor.failsafe_causes if c not in causes)

    try:
        st.loop.run(WARMUP_S, on_tick=on_tick)  # disarmed: every sensor (the DVL too) has reported
        st.loop.arm()
        st.loop.start_mission(resolved.mission)
        st.loop.run(seconds - WARMUP_S, on_tick=on_tick)
    finally:
        st.close()
    return results, causes, st


def one_fault(kind: str, signal: str | None = None, duration_s: float = 3.0, **extra) -> str:
    lines = ["[[faults.fault]]", f'kind = "{kind}"', f"start_s = {FAULT_AT_S}", f"duration_s = {duration_s}"]
    if signal:
        lines.append(f'signal = "{signal}"')
    lines += [f"{k} = {v}" for k, v in extra.items()]
    return "[faults]\nseed = 1\n" + "\n".join(lines) + "\n"


DETECTED = [
    # (kind, signal, extra, safety lines, the failsafe cause the station must reach)
    ("stale", "depth", {}, "", "depth_stale"),
    ("nan", "depth", {}, "", "depth_stale"),
    ("stale", "heading", {}, "", "heading_stale"),
    ("nan", "heading", {}, "", "heading_stale"),
    ("stale", "dvl", {}, "require_dvl = true", "dvl_stale"),
    ("nan", "dvl", {}, "require_dvl = true", "dvl_stale"),
    ("dropout", None, {"burst_s": 1.6, "period_s": 2.0}, "require_dvl = true", "dvl_stale"),
    ("latency", None, {"delay_s": 1.0}, "", "depth_stale"),
    ("link_down", None, {}, "", "link_lost"),
    ("read_error", None, {}, "", "driver_error"),
    ("write_error", None, {}, "", "driver_error"),
    ("clock_stall", None, {}, "", "depth_stale"),
    # fresh time stamps, wrong values (station/sensor_checks.py); frozen_s cut to 1 s to fit the
    # flight, on a mission that moves the frozen signal's axis (depth_step, paper_northbound)
    ("frozen", "depth", {}, "sensors = { frozen_s = 1.0 }", "depth_frozen"),
    ("frozen", "heading", {}, "sensors = { frozen_s = 1.0 }", "heading_frozen"),
    ("frozen", "dvl", {}, "require_dvl = true\nsensors = { frozen_s = 1.0 }", "dvl_frozen"),
    ("spike", "depth", {"spike_size": 2.0}, "", "depth_spike"),
    ("spike", "heading", {"spike_size": 60.0}, "", "heading_jump"),
    ("spike", "dvl", {"spike_size": 3.0}, "require_dvl = true", "dvl_spike"),
    ("heading_jump", None, {"jump_deg": 45.0}, "", "heading_jump"),
]
SENSOR_CAUSES = ("depth_frozen", "heading_frozen", "dvl_frozen", "depth_spike", "heading_jump", "dvl_spike")


@pytest.mark.parametrize("kind,signal,extra,safety,cause", DETECTED, ids=[f"{d[0]}:{d[1]}" for d in DETECTED])
def test_each_detected_fault_reaches_its_failsafe_and_never_thrusts_disarmed(tmp_path, kind, signal, extra, safety,
                                                                              cause):
    # a frozen value is seen only once the axis is commanded to move: the missions' steps (mission
    # time 2 s: the dive; 5 s: the turn, the north step; the mission starts 1.5 s after the run)
    frozen = kind == "frozen"
    path = station_file(tmp_path, one_fault(kind, signal, duration_s=6.0 if frozen else 3.0, **extra), safety)
    mission = {"frozen:depth": "depth_step", "frozen:dvl": "paper_northbound"}.get(f"{kind}:{signal}", "paper_yaw")
    log = tmp_path / "run.mcap" if cause in SENSOR_CAUSES else None
    results, causes, st = fly(path, FAULT_AT_S + (7.0 if frozen else 4.0), log_path=log, mission=mission)
    assert any(c.startswith(cause) for c in causes), causes
    first = next(r for r in results if r.safety_state == SafetyState.FAILSAFE)
    # after the fault, within the stale limits (frozen: once commanded for frozen_s)
    assert FAULT_AT_S <= first.t_s - results[0].t_s < FAULT_AT_S + (5.0 if frozen else 2.0)
    assert all(r.safety_state != SafetyState.FAILSAFE for r in results if r.t_s - results[0].t_s < FAULT_AT_S)
    for r in results:
        if r.safety_state in (SafetyState.DISARMED, SafetyState.ESTOP):
            assert r.commands.is_neutral
    assert isinstance(st.loop.driver, FaultyDriver)
    assert st.loop.driver.counts["faults_started"] == 1
    if cause in SENSOR_CAUSES:
        # the measured value is in the cause; the failsafe that needs the failed signal is neutral
        text = next(c for c in causes if c.startswith(cause))
        assert (" m" in text or " deg" in text) and ("rejected for" in text or "unchanged over" in text), text
        assert log is not None
        texts = [m["message"] for _, m in read_run(log).messages["/events"]]
        assert any(f"FAILSAFE ({cause}: " in t for t in texts), texts  # logged, with the value
        assert any(t.startswith(("depth ", "heading ", "dvl ")) for t in texts)  # the checks' own event
        failsafe = [r for r in results if r.safety_state == SafetyState.FAILSAFE]
        if not cause.startswith("dvl"):
            assert all(r.commands.is_neutral for r in failsafe)
        else:  # the DVL is not needed to hold depth and heading
            assert not all(r.commands.is_neutral for r in failsafe)


def test_rare_depth_spikes_are_rejected_without_a_failsafe_and_reported_once_a_second(tmp_path):
    """One spiking sample in ten is rejected (the last good one held) and flown through; an
    event says so, then a count, not one event per sample."""
    faults = "[faults]\nseed = 5\n" + "\n".join([
        '[[faults.fault]]\nkind = "spike"\nsignal = "depth"\nstart_s = 2.0\nduration_s = 3.0\n'
        'spike_size = 3.0\nprobability = 0.1',
    ]) + "\n"
    log = tmp_path / "run.mcap"
    results, causes, st = fly(station_file(tmp_path, faults), 7.0, log_path=log)
    assert causes == []
    t0 = results[0].t_s
    depths = [r.state.depth_m for r in results if 2.0 <= r.t_s - t0 < 5.0]
    assert max(depths) - min(depths) < 1.0  # no 3 m spike reached the controller
    texts = [m["message"] for _, m in read_run(log).messages["/events"]]
    rejected = [t for t in texts if t.startswith("depth sample rejected") or t.startswith("depth: ")]
    assert 1 <= len(rejected) <= 12, rejected
    assert any(" more samples rejected in " in t or " more since the last report" in t for t in texts)


def test_sensor_faults_the_station_cannot_see_are_flown_through(tmp_path):
    """a frozen depth shorter than frozen_s, a heading jump below the check's band, a short
    latency, short DVL dropouts and a lost uplink: no failsafe (docs/safety.md lists them)."""
    faults = "[faults]\nseed = 2\n" + "\n".join([
        '[[faults.fault]]\nkind = "frozen"\nsignal = "depth"\nstart_s = 2.0\nduration_s = 1.0',
        '[[faults.fault]]\nkind = "heading_jump"\nstart_s = 3.5\nduration_s = 1.0\njump_deg = 15.0',
        '[[faults.fault]]\nkind = "latency"\nstart_s = 5.0\nduration_s = 1.0\ndelay_s = 0.2',
        '[[faults.fault]]\nkind = "dropout"\nstart_s = 6.5\nduration_s = 3.0\nburst_s = 0.4\nperiod_s = 1.0',
        '[[faults.fault]]\nkind = "link_up"\nstart_s = 10.0\nduration_s = 1.0',
    ]) + "\n"
    results, causes, st = fly(station_file(tmp_path, faults, "require_dvl = true"), 12.0)
    assert causes == []
    t0 = results[0].t_s
    frozen = {r.state.depth_m for r in results if 2.05 <= r.t_s - t0 < 2.95}
    assert len(frozen) == 1  # the same depth, fresh time stamps
    assert st.loop.driver.counts["faults_started"] == 5 and st.loop.driver.counts["writes_dropped"] > 40
    # the 15 deg jump is held off for (15 - 3) / 120 s, then let in: one step of ~15 deg in the estimate
    headings = [r.state.heading_rad for r in results if 3.45 <= r.t_s - t0 < 4.0]
    steps = [math.degrees(abs(math.remainder(b - a, 2 * math.pi))) for a, b in zip(headings, headings[1:])]
    assert max(steps) == pytest.approx(15.0, abs=3.0)


def test_every_fault_start_and_end_is_in_the_log(tmp_path):
    faults = one_fault("stale", "depth", duration_s=2.0)
    log = tmp_path / "run.mcap"
    fly(station_file(tmp_path, faults), FAULT_AT_S + 4.0, log_path=log)
    texts = [m["message"] for _, m in read_run(log).messages["/events"]]
    assert "fault injected: stale:depth from 4 s for 2 s" in texts
    assert "fault ended: stale:depth" in texts
    assert any("FAILSAFE (depth_stale" in t for t in texts)


# -- the wrapper alone ----------------------------------------------------------------------
class Inner:
    """A driver with fixed fresh measurements, to see exactly what the wrapper changes."""

    n_thrusters = 2

    def __init__(self) -> None:
        self.written: list[ThrusterCommands] = []

    def open(self) -> None: ...

    def close(self) -> None: ...

    def arm(self) -> None: ...

    def disarm(self) -> None: ...

    def read(self, now_s: float) -> Measurement:
        return Measurement(depth_m=1.0 + now_s, depth_time_s=now_s, heading_rad=0.1, attitude_time_s=now_s,
                           yaw_rate_rad_s=0.0, dvl_velocity_m_s=(0.2, 0.0, 0.0), dvl_valid=True, dvl_time_s=now_s)

    def write(self, commands: ThrusterCommands) -> None:
        self.written.append(commands)

    def health(self, now_s: float) -> Health:
        return Health()

    def advance_to(self, t_s: float) -> str:
        return f"advanced to {t_s}"


def wrapper(*specs: FaultSpec, sleeps: list[float] | None = None) -> FaultyDriver:
    return FaultyDriver(Inner(), FaultPlan(seed=3, fault=list(specs)),  # type: ignore[arg-type]
                        sleep=(sleeps.append if sleeps is not None else lambda s: None))


def test_a_hang_blocks_one_read_and_other_calls_pass_through():
    sleeps: list[float] = []
    d = wrapper(FaultSpec(kind="hang", start_s=1.0, duration_s=5.0, hang_s=0.3), sleeps=sleeps)
    for t in (0.0, 0.5, 1.0, 1.5, 2.0):
        d.read(t)
    assert sleeps == [0.3]
    assert d.advance_to(2.0) == "advanced to 2.0"  # type: ignore[attr-defined]


def test_spikes_stale_and_link_loss_as_the_station_reads_them():
    d = wrapper(FaultSpec(kind="spike", signal="depth", start_s=1.0, duration_s=1.0, spike_size=4.0, probability=1.0),
                FaultSpec(kind="link_down", start_s=3.0, duration_s=2.0, link_timeout_s=0.5))
    d.read(0.0)  # the plan's times count from the first read
    assert d.read(0.5).depth_m == pytest.approx(1.5)
    assert abs(d.read(1.5).depth_m - 2.5) == pytest.approx(4.0)
    assert d.read(2.5).depth_m == pytest.approx(3.5)  # the spike ended
    held = d.read(3.2)
    assert held.depth_time_s == pytest.approx(2.5)  # the last measurement before the link went
    assert d.health(3.2).ok
    h = d.health(3.6)
    assert not h.ok and "link_lost" in h.faults and h.link_age_s == pytest.approx(0.6)
    with pytest.raises(DriverError, match="link is down"):
        d.arm()
    assert d.health(5.1).ok and d.read(5.1).depth_time_s == pytest.approx(5.1)
    assert [what for _, what, _ in d.log] == ["start", "end", "start", "end"]
    assert [text for _, _, text in d.drain_events()][0] == "fault injected: spike:depth from 1 s for 1 s"
    assert d.drain_events() == []


def test_uplink_loss_drops_commands_then_the_vehicle_goes_neutral():
    d = wrapper(FaultSpec(kind="link_up", start_s=1.0, duration_s=2.0, vehicle_timeout_s=0.5))
    push = ThrusterCommands((0.5, 0.5), (1700, 1700))
    for t in (0.0, 1.1, 1.7, 3.5):
        d.read(t)
        d.write(push)
    inner = d.inner
    assert [c.is_neutral for c in inner.written] == [False, True, False]  # type: ignore[attr-defined]
    assert d.counts["writes_dropped"] == 2


def test_random_faults_follow_the_seed():
    plan = {"seed": 11, "random": {"kinds": ["stale:depth", "link_down", "read_error"], "mean_interval_s": 30.0,
                                   "until_s": 600.0}}
    a = FaultPlan.model_validate(plan).schedule()
    b = FaultPlan.model_validate(plan).schedule()
    c = FaultPlan.model_validate({**plan, "seed": 12}).schedule()
    assert a == b and a != c
    assert len(a) >= 5 and {f.label for f in a} == {"stale:depth", "link_down", "read_error"}
    assert all(later.start_s - earlier.end_s >= 10.0 for earlier, later in zip(a, a[1:]))  # min_gap_s
    assert all(1.0 <= f.duration_s <= 4.0 and f.end_s <= 600.0 + 4.0 for f in a)


@pytest.mark.parametrize("text,key", [
    ('[faults]\n[[faults.fault]]\nkind = "melt"\nstart_s = 1\n', "faults.fault[0].kind"),
    ('[faults]\n[[faults.fault]]\nkind = "stale"\nstart_s = 1\n', "signal"),
    ('[faults]\n[[faults.fault]]\nkind = "link_down"\nsignal = "depth"\nstart_s = 1\n', "signal"),
    ('[faults]\n[faults.random]\nkinds = ["stale"]\nuntil_s = 10\n', "kinds"),
    ('[faults]\nseed = -1\n', "faults.seed"),
    ('seed = 1\n', "faults"),
])
def test_bad_fault_files_name_the_key(tmp_path, text, key):
    path = tmp_path / "faults.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_faults(path)
    assert str(path) in str(err.value) and key in str(err.value)


def test_sim_with_a_faults_file_on_the_command_line(tmp_path):
    faults = tmp_path / "f.toml"
    faults.write_text(one_fault("link_down", duration_s=2.0))
    log = tmp_path / "run.mcap"
    out = subprocess.run([EXE, "sim", "--mission", "paper_yaw", "--duration", "8", "--faults", str(faults),
                          "--out", str(log), "--no-progress"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    texts = [m["message"] for _, m in read_run(log).messages["/events"]]
    assert "fault injected: link_down from 4 s for 2 s" in texts and any("link_lost" in t for t in texts)
    bad = tmp_path / "bad.toml"
    bad.write_text('[faults]\n[[faults.fault]]\nkind = "melt"\nstart_s = 1\n')
    out = subprocess.run([EXE, "sim", "--faults", str(bad), "--out", str(tmp_path / "x.mcap")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and str(bad) in out.stderr and "kind" in out.stderr
    assert not (tmp_path / "x.mcap").exists()


def test_sim_with_a_spiking_depth_on_the_command_line(tmp_path):
    """As an operator rehearses it: the faults file on the command line, the log read back."""
    faults = tmp_path / "f.toml"
    faults.write_text(one_fault("spike", "depth", duration_s=2.0, spike_size=2.0))
    log = tmp_path / "run.mcap"
    out = subprocess.run([EXE, "sim", "--mission", "paper_yaw", "--duration", "8", "--faults", str(faults),
                          "--out", str(log), "--no-progress"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    texts = [m["message"] for _, m in read_run(log).messages["/events"]]
    assert any(t.startswith("depth sample rejected: ") and "holding " in t for t in texts), texts
    assert any(t.startswith("safety: MISSION -> FAILSAFE (depth_spike: ") for t in texts), texts
    assert sum(t.startswith("depth sample rejected") for t in texts) <= 3  # once a second at most


def test_a_bad_sensor_limit_in_the_station_file_is_refused_naming_the_key(tmp_path):
    path = station_file(tmp_path, "", "sensors = { max_yaw_rate_deg_s = -5 }")
    out = subprocess.run([EXE, "check-config", str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "safety.sensors.max_yaw_rate_deg_s" in out.stderr and "-5" in out.stderr, out
    log = tmp_path / "x.mcap"
    out = subprocess.run([EXE, "sim", "--config", str(path), "--out", str(log)], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 2 and "max_yaw_rate_deg_s" in out.stderr and not log.exists()
    assert "Traceback" not in out.stderr
