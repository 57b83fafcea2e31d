"""Signing keys from a file: raw 32 bytes, 64 hex digits, or a MAVProxy-style passphrase."""

from __future__ import annotations

import hashlib

import pytest

from drivers.mavlink.signing import key_from_bytes, load_signing_key
from drivers.messages import DriverError


def test_raw_hex_and_passphrase_forms(tmp_path) -> None:
    raw = bytes(range(32))
    assert key_from_bytes(raw) == raw
    assert key_from_bytes((raw.hex() + "\n").encode()) == raw
    # MAVProxy "signing setup blue robotics": sha256 of the passphrase
    assert key_from_bytes(b"blue robotics\n") == hashlib.sha256(b"blue robotics").digest()
    path = tmp_path / "rov.key"
    path.write_text("  correct horse battery staple  \n")
    assert load_signing_key(path) == hashlib.sha256(b"correct horse battery staple").digest()


def test_unusable_files_are_named(tmp_path) -> None:
    empty = tmp_path / "empty.key"
    empty.write_bytes(b"   \n")
    with pytest.raises(DriverError, match="empty.key: empty"):
        load_signing_key(empty)
    binary = tmp_path / "bin.key"
    binary.write_bytes(b"\xff\xfe\x00" * 5)
    with pytest.raises(DriverError, match="neither a 32-byte key nor UTF-8"):
        load_signing_key(binary)
