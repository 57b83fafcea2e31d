"""The shipped DBC: complete, consistent, and every message round-trips encode/decode."""

from __future__ import annotations

import math

import cantools
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drivers.socketcan import dbc as dbcmod
from drivers.socketcan.dbc import DbcError, SignalRef

DB = dbcmod.load_dbc(dbcmod.dbc_path("rov"))
MESSAGES = [m.name for m in DB.messages]


def test_the_dbc_describes_a_complete_vehicle():
    assert set(MESSAGES) == {
        "THR_CMD_1_4", "THR_CMD_5_8", "STATION_HEARTBEAT", "ARM_REQUEST", "ARM_ACK",
        "DEPTH", "ATTITUDE", "DVL_VELOCITY", "DVL_ALTITUDE", "VEHICLE_STATUS",
    }
    thrusters = [s for name in ("THR_CMD_1_4", "THR_CMD_5_8") for s in DB.get_message_by_name(name).signals
                 if s.name.startswith("T")]
    assert [s.name for s in thrusters] == [f"T{i}" for i in range(1, 9)]
    assert all(s.is_signed and (s.minimum, s.maximum) == (-1, 1) for s in thrusters)
    status = {s.name for s in DB.get_message_by_name("VEHICLE_STATUS").signals}
    assert {"Armed", "Leak", "BatteryVoltage", "FaultThruster", "CommandTimeout", "Counter"} <= status
    dvl = {s.name for s in DB.get_message_by_name("DVL_VELOCITY").signals}
    assert {"VelX", "VelY", "VelZ", "Valid", "Fom"} <= dvl
    # every periodic frame carries a rolling counter; the request/ack pair a token instead
    for m in DB.messages:
        names = {s.name for s in m.signals}
        assert ("Counter" in names) != (m.name in ("ARM_REQUEST", "ARM_ACK")), m.name


def test_the_thruster_scale_resolves_a_ten_thousandth_of_full_command():
    t1 = DB.get_message_by_name("THR_CMD_1_4").get_signal_by_name("T1")
    lo, hi = dbcmod.physical_range(t1)
    assert (lo, hi) == (-1.0, 1.0)
    assert t1.scale <= 1.25e-4


def test_written_back_by_cantools_it_reads_the_same():
    text = DB.as_dbc_string()
    again = cantools.database.load_string(text, database_format="dbc")
    for m in DB.messages:
        other = again.get_message_by_name(m.name)
        assert (other.frame_id, other.length, other.cycle_time) == (m.frame_id, m.length, m.cycle_time)
        assert [(s.name, s.start, s.length, s.scale, s.offset, s.unit) for s in other.signals] == [
            (s.name, s.start, s.length, s.scale, s.offset, s.unit) for s in m.signals
        ]


def _message_values(name: str):
    m = DB.get_message_by_name(name)
    fields = {}
    for s in m.signals:
        lo, hi = dbcmod.physical_range(s)
        raw_lo = math.ceil((lo - s.offset) / s.scale - 1e-9)
        raw_hi = math.floor((hi - s.offset) / s.scale + 1e-9)
        fields[s.name] = st.integers(raw_lo, raw_hi).map(lambda r, s=s: r * s.scale + s.offset)
    return st.fixed_dictionaries(fields)


@pytest.mark.parametrize("name", MESSAGES)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_every_message_round_trips(name, data):
    m = DB.get_message_by_name(name)
    values = data.draw(_message_values(name))
    payload = m.encode(values, strict=True)
    assert len(payload) == m.length
    decoded = m.decode(payload, decode_choices=False)
    for s in m.signals:
        assert decoded[s.name] == pytest.approx(values[s.name], abs=s.scale / 2), s.name


def test_units_convert_to_si():
    heading = dbcmod.signal(DB, SignalRef("ATTITUDE", "Heading"))
    assert dbcmod.si_factor(heading, "angle") == pytest.approx(math.pi / 180)
    with pytest.raises(DbcError, match="unit 'deg': expected a length unit, one of 'm', 'cm', 'mm'"):
        dbcmod.si_factor(heading, "length")


def test_signal_names_are_checked():
    assert SignalRef.parse("DEPTH.Depth") == SignalRef("DEPTH", "Depth")
    for bad in ("DEPTH", ".Depth", "DEPTH.", "A.B.C"):
        with pytest.raises(DbcError, match="expected 'MESSAGE.Signal'"):
            SignalRef.parse(bad)
    with pytest.raises(DbcError, match="expected a message of the DBC, one of: THR_CMD_1_4"):
        dbcmod.signal(DB, SignalRef("DEPHT", "Depth"))
    with pytest.raises(DbcError, match="expected a signal of message DEPTH, one of: Depth, Counter"):
        dbcmod.signal(DB, SignalRef("DEPTH", "Dpth"))


def test_a_broken_dbc_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.dbc"
    bad.write_text('VERSION ""\nBO_ 1 X: 8 A\n SG_ S : 0|99@1+ (1,0) [0|1] "" A\n')
    with pytest.raises(DbcError, match="bad.dbc: not a valid DBC file"):
        dbcmod.load_dbc(bad)
    with pytest.raises(DbcError, match="missing.dbc: DBC file does not exist"):
        dbcmod.load_dbc(tmp_path / "missing.dbc")


def test_names_resolve_to_shipped_files_and_paths_stay_paths(tmp_path, monkeypatch):
    assert dbcmod.dbc_path("rov") == dbcmod.SHIPPED_DBC_DIR / "rov.dbc"
    assert dbcmod.dbc_path("vehicles/other.dbc", tmp_path) == tmp_path / "vehicles/other.dbc"
    monkeypatch.setenv("ROV_STATION_CONFIGS", str(tmp_path))
    assert dbcmod.dbc_path("rov") == tmp_path / "can" / "rov.dbc"
