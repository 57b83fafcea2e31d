"""A run's frames written in candump -L format (python-can's log writer) and replayed: the
replayed vehicle frames give a fresh driver the same measurement the live one ended with."""

from __future__ import annotations

import dataclasses
import math
import time

import can
import pytest

from drivers.messages import ThrusterCommands
from drivers.socketcan import SocketCanDriver
from drivers.socketcan.candump import read_log, replay
from sim.can_vehicle import CanVehicle, RealtimeRunner, virtual_channel
from sim.vehicle import SimVehicle


def fields(m):
    """The values, not the times: arrival (station clock) and bus time stamps (a replay is on
    the bus at replay time) differ between a run and its replay."""
    return {f.name: getattr(m, f.name) for f in dataclasses.fields(m) if not f.name.endswith(("_time_s", "_sample_s"))}


def same(a, b):
    if isinstance(a, tuple):
        return all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


def test_a_run_is_recorded_and_replays_to_the_same_measurement(params, clock, tmp_path):
    log = tmp_path / "run.log"
    channel = virtual_channel("candump")
    bus = can.Bus(interface="virtual", channel=channel)
    vehicle = CanVehicle(SimVehicle(params, seed=2, initial_eta=(0, 0, 1.0, 0, 0, 0.5)), bus)
    live = SocketCanDriver({"interface": "virtual", "channel": channel, "candump": str(log)},
                           vehicle=params, now=clock)
    runner = RealtimeRunner(vehicle)
    try:
        live.open()
        runner.start()
        assert live.store.wait_for_frames(100, timeout_s=10.0)
        for _ in range(5):
            live.write(ThrusterCommands.neutral(8))
        runner.stop()
        assert live.store.wait_for_frames(vehicle.counts["tx_frames"], timeout_s=5.0)
        final = live.read(clock())
        sent_by_station = live.tx_frames
    finally:
        runner.stop()
        live.close()
        bus.shutdown()

    frames = read_log(log)
    received = [m for m in frames if m.is_rx]
    assert len(received) == vehicle.counts["tx_frames"]
    assert len(frames) - len(received) >= sent_by_station  # the station's own frames, marked T
    first = log.read_text().splitlines()[0]
    assert first.startswith("(") and f" {channel} " in first and "#" in first

    replay_channel = virtual_channel("replay")
    source = can.Bus(interface="virtual", channel=replay_channel)
    fresh = SocketCanDriver({"interface": "virtual", "channel": replay_channel}, vehicle=params, now=clock)
    try:
        fresh.open()
        sent = replay(log, source)
        assert sent == len(received)
        assert fresh.store.wait_for_frames(sent, timeout_s=5.0)
        again = fresh.read(clock())
        counts = fresh.health(clock()).counters
    finally:
        fresh.close()
        source.shutdown()
    assert counts["rx_frames"] == sent and counts["rx_stale_counter"] == 0
    live_fields, replay_fields = fields(final), fields(again)
    assert all(same(live_fields[k], replay_fields[k]) for k in live_fields), (live_fields, replay_fields)
    assert not math.isnan(again.depth_m) and again.depth_m == pytest.approx(1.0, abs=0.1)


def test_replay_can_keep_the_recorded_spacing(tmp_path):
    log = tmp_path / "spaced.log"
    log.write_text("(100.000000) vcan0 200#E8030000 R\n(100.050000) vcan0 200#E8030001 R\n"
                   "(100.060000) vcan0 100#0000000000000000 T\n")
    channel = virtual_channel("spacing")
    a, b = can.Bus(interface="virtual", channel=channel), can.Bus(interface="virtual", channel=channel)
    try:
        started_s = time.time()
        assert replay(log, a, realtime=True) == 2  # the T frame is the station's own: not replayed
        got = [b.recv(1.0), b.recv(1.0)]
        assert [bytes(m.data) for m in got] == [bytes.fromhex("E8030000"), bytes.fromhex("E8030001")]
        # python-can's MessageSync keeps the recorded schedule from the replay's start, so the second
        # frame leaves no earlier than 50 ms after it (a late first frame shortens the gap between
        # the two, a loaded machine can only delay both), not back to back
        assert 0.049 <= got[1].timestamp - started_s < 0.5
    finally:
        a.shutdown()
        b.shutdown()
