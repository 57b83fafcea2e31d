"""JSON encoding of log messages: strict JSON out, whatever numbers come in.

Python's ``json`` writes NaN and infinity as the bare words ``NaN`` / ``Infinity``, which
are not JSON (Foxglove and every strict parser reject them). A signal that is unknown is
NaN inside the station, so here it becomes ``null``; the topic schemas type such fields
``["number", "null"]``. numpy scalars and arrays (``np.float32``, ``np.int64``,
``np.bool_``, small ``ndarray``) are encoded through their ``tolist()``.

The fast path is the C encoder; the NaN rewrite only runs on text that contains
the words, and skips over JSON strings so that a message text saying "NaN" stays intact.
"""

from __future__ import annotations

import json
import re
from typing import Any

# A JSON string literal (kept as it is) or one of the non-JSON words Python writes for
# non-finite floats (replaced by null). Scanning left to right, a string is consumed whole,
# so the words are matched only outside strings.
_STRING_OR_NON_FINITE = re.compile(r'"(?:[^"\\]|\\.)*"|-?Infinity|NaN')


def _null_outside_strings(match: re.Match[str]) -> str:
    text = match.group(0)
    return text if text[0] == '"' else "null"


def null_for_non_finite(text: str) -> str:
    """Replace the bare words NaN, Infinity, -Infinity of Python's JSON output by null.

    Words inside JSON strings stay. Without a backslash in the text every quote delimits a
    string, so the parity of the quotes before a word tells whether it is inside one
    (str.find and str.count, a few times faster than the regex); with a backslash (escaped
    quotes possible) the exact regex scan is used.
    """
    if "\\" in text:
        return _STRING_OR_NON_FINITE.sub(_null_outside_strings, text)
    for word in ("NaN", "Infinity"):
        pos = text.find(word)
        if pos < 0:
            continue
        parts: list[str] = []
        last = counted = quotes = 0
        while pos >= 0:
            quotes += text.count('"', counted, pos)
            counted = pos
            if not quotes & 1:  # outside a string
                start = pos - 1 if text[pos - 1] == "-" else pos
                parts.append(text[last:start])
                parts.append("null")
                last = pos + len(word)
            pos = text.find(word, pos + len(word))
        parts.append(text[last:])
        text = "".join(parts)
    return text


def _default(obj: Any) -> Any:
    """Encode what the C encoder does not know: numpy scalars and arrays (via ``tolist``)."""
    tolist = getattr(obj, "tolist", None)
    if tolist is not None:
        return tolist()
    raise TypeError(
        f"cannot encode a {type(obj).__name__} as JSON (expected dict, list, str, number, bool, None)"
    )


_ENCODER = json.JSONEncoder(allow_nan=True, check_circular=False, separators=(",", ":"), default=_default)


def encode_json(message: Any) -> bytes:
    """``message`` as compact UTF-8 JSON; NaN and +-inf become ``null``.

    Raises TypeError for values JSON cannot represent (sets, arbitrary objects), and
    RecursionError for self-referencing containers.
    """
    text = _ENCODER.encode(message)
    if "NaN" in text or "Infinity" in text:
        text = null_for_non_finite(text)
    return text.encode("utf-8")
