"""The station's side of the liveness and arming protocol: its heartbeat frame, and arm /
disarm requests carrying a token that the vehicle's acknowledgement must echo."""

from __future__ import annotations

import can
from cantools.database.can import Database

from drivers.socketcan import dbc as dbcmod
from drivers.socketcan.codec import FrameEncoder, choice_name, choice_value
from drivers.socketcan.dbc import SignalRef
from drivers.socketcan.settings import CommandMap
from drivers.socketcan.store import FrameStore

DEFAULT_HEARTBEAT_S = 0.2


class StationHeartbeat:
    """The heartbeat frame; its state signal says DISARMED or ARMED (the DBC's choice values,
    else 0/1). Period: the setting, else the DBC's cycle time of the frame, else 0.2 s."""

    def __init__(self, db: Database, state: str, counter_signal: str, period_s: float | None) -> None:
        ref = SignalRef.parse(state)
        self._signal = ref.signal
        self._encoder = FrameEncoder(dbcmod.message(db, ref.message), counter_signal)
        message = self._encoder.message
        self._values = {armed: choice_value(message, ref.signal, "ARMED" if armed else "DISARMED", int(armed))
                        for armed in (False, True)}
        self.message_name = message.name
        self.period_s = period_s or dbcmod.cycle_time_s(message) or DEFAULT_HEARTBEAT_S

    def frame(self, armed: bool) -> can.Message:
        return self._encoder.encode({self._signal: self._values[armed]})


class ArmHandshake:
    """Requests (arm or disarm, with a token) and the matching of acknowledgements."""

    def __init__(self, db: Database, commands: CommandMap) -> None:
        self._db = db
        request = SignalRef.parse(commands.arm_request)
        self._request_signal = request.signal
        self._token_signal = SignalRef.parse(commands.arm_token).signal
        self._encoder = FrameEncoder(dbcmod.message(db, request.message), None)
        self._values = {want: choice_value(self._encoder.message, request.signal, "ARM" if want else "DISARM",
                                           int(want)) for want in (False, True)}
        self._ack_token = SignalRef.parse(commands.ack_token)
        self._ack_armed = SignalRef.parse(commands.ack_armed)
        self._ack_result = SignalRef.parse(commands.ack_result)
        self.request_message = request.message
        self.ack_message = self._ack_token.message
        self.token = 0

    def new_request(self, store: FrameStore) -> tuple[int, int]:
        """A fresh token, and the acknowledgement sequence number its answer must exceed."""
        self.token = (self.token + 1) % 256
        before = store.latest(self.ack_message)
        return self.token, 0 if before is None else before.seq

    def frame(self, want: bool) -> can.Message:
        """The request frame (arm if ``want``) with the current token."""
        return self._encoder.encode({self._request_signal: self._values[want], self._token_signal: self.token})

    def answer(self, store: FrameStore, token: int, seq0: int) -> tuple[bool, str] | None:
        """(vehicle armed, result name) of the acknowledgement of request ``token``, if it came."""
        ack = store.latest(self.ack_message)
        if ack is None or ack.seq <= seq0 or int(ack.values[self._ack_token.signal]) != token:
            return None
        result = choice_name(dbcmod.message(self._db, self._ack_result.message), self._ack_result.signal,
                             ack.values[self._ack_result.signal])
        return bool(ack.values[self._ack_armed.signal]), result
