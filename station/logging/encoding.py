"""JSON encoding of log messages: strict JSON out, whatever numbers come in.

Encoding, not writing, is the logging cost (docs/design.md section 7: json.dumps of a 200-byte dict
is about 5 us). orjson encodes in about a tenth of that and already writes NaN and
infinity as ``null`` (Python's ``json`` writes the bare words ``NaN`` / ``Infinity``, which
are not JSON and which Foxglove rejects); a signal that is unknown is NaN inside the
station, and the topic schemas type such fields ``["number", "null"]``. numpy scalars and
arrays are encoded natively.
"""

from __future__ import annotations

from typing import Any

import orjson

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS


def _default(obj: Any) -> Any:
    """What orjson does not know but can become JSON: objects with ``tolist`` (numpy)."""
    tolist = getattr(obj, "tolist", None)
    if tolist is not None:
        return tolist()
    raise TypeError(
        f"cannot encode a {type(obj).__name__} as JSON (expected dict, list, str, number, bool, None)"
    )


def encode_json(message: Any) -> bytes:
    """``message`` as compact UTF-8 JSON; NaN and +-inf become ``null``.

    Raises TypeError for values JSON cannot represent (sets, arbitrary objects, circular
    containers).
    """
    try:
        return orjson.dumps(message, default=_default, option=_OPTIONS)
    except orjson.JSONEncodeError as exc:
        raise TypeError(str(exc)) from exc
