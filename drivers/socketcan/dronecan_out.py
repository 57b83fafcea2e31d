"""Optional output profile: thrusters driven by DroneCAN ESC ``RawCommand`` broadcasts.

``uavcan.equipment.esc.RawCommand`` carries one saturated int14 per ESC (-8191 .. 8191, 0
neutral). The message (14 bytes for 8 ESCs) goes out as a DroneCAN multi-frame transfer on
29-bit identifiers, built by the ``dronecan`` package (tail bytes, toggle, transfer CRC).
Sensors, status and arming stay on the DBC frames.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import can

RAW_COMMAND_MAX = 8191


class RawCommandFrames:
    """Encodes normalised thruster commands into RawCommand transfers, one per call."""

    def __init__(self, n_thrusters: int, *, node_id: int, priority: int, esc_index: Sequence[int] | None) -> None:
        import dronecan  # imported on use: its DSDL parse takes about half a second

        self._dronecan = dronecan
        self._index = tuple(range(n_thrusters)) if esc_index is None else tuple(esc_index)
        if len(self._index) != n_thrusters:
            raise ValueError(
                f"dronecan.esc_index has {len(self._index)} entries: expected one per thruster ({n_thrusters})"
            )
        self._n_escs = max(self._index) + 1
        self._node_id = node_id
        self._priority = priority
        self._transfer_id = 0
        self.message_names = ("uavcan.equipment.esc.RawCommand",)

    def frames(self, normalised: Sequence[float], pwm_us: Sequence[int] = ()) -> list[can.Message]:
        cmd = [0] * self._n_escs
        for i, esc in enumerate(self._index):
            c = float(normalised[i])
            if not math.isfinite(c):
                raise ValueError(f"thruster {i} command is {c}: expected a finite number in [-1, 1]")
            cmd[esc] = int(round(min(max(c, -1.0), 1.0) * RAW_COMMAND_MAX))
        payload = self._dronecan.uavcan.equipment.esc.RawCommand(cmd=cmd)
        transfer = self._dronecan.transport.Transfer(
            transfer_id=self._transfer_id,
            source_node_id=self._node_id,
            payload=payload,
            transfer_priority=self._priority,
        )
        self._transfer_id = (self._transfer_id + 1) % 32
        return [
            can.Message(arbitration_id=f.message_id, is_extended_id=True, data=bytes(f.bytes))
            for f in transfer.to_frames()
        ]

    def neutral(self) -> list[can.Message]:
        return self.frames((0.0,) * len(self._index))
