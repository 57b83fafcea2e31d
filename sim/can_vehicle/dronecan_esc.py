"""DroneCAN ESCs on the simulated vehicle: reassemble ``uavcan.equipment.esc.RawCommand``
transfers (multi-frame, CRC-checked by the ``dronecan`` package) into thruster commands."""

from __future__ import annotations

from collections.abc import Sequence

import can
import numpy as np

RAW_COMMAND_MAX = 8191


class RawCommandReceiver:
    """Feeds 29-bit frames; returns the normalised commands when a RawCommand completes."""

    def __init__(self, n_thrusters: int, esc_index: Sequence[int] | None = None) -> None:
        import dronecan  # imported on use: its DSDL parse takes about half a second

        self._dronecan = dronecan
        self._manager = dronecan.transport.TransferManager()
        self._dtid = dronecan.uavcan.equipment.esc.RawCommand.default_dtid
        self._index = tuple(range(n_thrusters)) if esc_index is None else tuple(esc_index)
        self.transfers = 0
        self.errors = 0

    def feed(self, msg: can.Message) -> np.ndarray | None:
        if not msg.data or ((msg.arbitration_id >> 8) & 0xFFFF) != self._dtid or msg.arbitration_id & 0x80:
            return None
        frame = self._dronecan.transport.Frame(msg.arbitration_id, bytes(msg.data))
        try:
            frames = self._manager.receive_frame(frame)
            if not frames:
                return None
            transfer = self._dronecan.transport.Transfer()
            transfer.from_frames(frames)
        except Exception:  # a broken transfer (toggle, CRC, length): drop it
            self.errors += 1
            return None
        raw = list(transfer.payload.cmd)
        self.transfers += 1
        out = np.zeros(len(self._index))
        for i, esc in enumerate(self._index):
            if esc < len(raw):
                out[i] = max(-1.0, min(1.0, raw[esc] / RAW_COMMAND_MAX))
        return out
