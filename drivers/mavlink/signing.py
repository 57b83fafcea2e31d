"""MAVLink 2 signing keys from a file.

The file named by ``signing_key_file`` holds the 32-byte secret in one of three forms, tried
in this order:

1. exactly 32 bytes: the raw key;
2. 64 hexadecimal digits (surrounding whitespace ignored): the key in hex;
3. anything else: a passphrase (UTF-8, surrounding whitespace stripped), hashed with SHA-256
   into the key, exactly as MAVProxy's ``signing setup PASSPHRASE`` does
   (MAVProxy/modules/mavproxy_signing.py: ``hashlib.sha256(passphrase.encode()).digest()``).
   The same passphrase typed into MAVProxy therefore gives the same key.
"""

from __future__ import annotations

import hashlib
import string
from pathlib import Path

from drivers.messages import DriverError

KEY_LEN = 32


def key_from_bytes(data: bytes) -> bytes:
    """The 32-byte key encoded in ``data`` (raw, hex, or a passphrase)."""
    if len(data) == KEY_LEN:
        return bytes(data)
    try:
        text = data.decode("utf-8").strip()
    except UnicodeDecodeError:
        raise ValueError(
            f"{len(data)} bytes that are neither a 32-byte key nor UTF-8 text (hex key or passphrase)"
        ) from None
    if len(text) == 2 * KEY_LEN and all(c in string.hexdigits for c in text):
        return bytes.fromhex(text)
    if not text:
        raise ValueError("empty: expected a 32-byte key, 64 hex digits or a passphrase")
    return hashlib.sha256(text.encode("utf-8")).digest()


def load_signing_key(path: str | Path) -> bytes:
    """Read a signing key file; DriverError naming the file when it is missing or unusable."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DriverError(f"signing_key_file {path}: cannot read it ({exc.strerror or exc})") from None
    try:
        return key_from_bytes(data)
    except ValueError as exc:
        raise DriverError(f"signing_key_file {path}: {exc}") from None
