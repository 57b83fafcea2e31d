"""encode_json: strict JSON, NaN/inf -> null outside strings, numpy values."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from station.logging.encoding import encode_json


def _strict_loads(data: bytes) -> Any:
    def reject(word: str) -> None:
        raise ValueError(f"non-JSON constant {word}")

    return json.loads(data, parse_constant=reject)


def _reference(value: Any) -> Any:
    """What the encoder should produce, computed the slow obvious way."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _reference(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_reference(v) for v in value]
    return value


def test_non_finite_numbers_become_null() -> None:
    out = encode_json({"a": math.nan, "b": math.inf, "c": -math.inf, "d": [1.5, math.nan], "e": 2})
    assert _strict_loads(out) == {"a": None, "b": None, "c": None, "d": [1.5, None], "e": 2}
    assert b"NaN" not in out and b"Infinity" not in out


def test_words_inside_strings_are_kept() -> None:
    msg = {
        "cause": "depth NaN, Infinity and -Infinity",
        "x": math.nan,
        'quote"NaN': 'a\\NaN"b',
        "y": -math.inf,
    }
    decoded = _strict_loads(encode_json(msg))
    assert decoded == {
        "cause": "depth NaN, Infinity and -Infinity",
        "x": None,
        'quote"NaN': 'a\\NaN"b',
        "y": None,
    }


def test_numpy_scalars_and_arrays_encode() -> None:
    msg = {
        "f32": np.float32(0.5),
        "f64": np.float64(math.nan),
        "i": np.int64(7),
        "b": np.bool_(True),
        "arr": np.array([1.0, np.inf, 2.0]),
        "m": np.zeros((2, 2), dtype=np.int32),
    }
    assert _strict_loads(encode_json(msg)) == {
        "f32": 0.5,
        "f64": None,
        "i": 7,
        "b": True,
        "arr": [1.0, None, 2.0],
        "m": [[0, 0], [0, 0]],
    }


def test_unencodable_value_names_its_type() -> None:
    with pytest.raises(TypeError, match="set"):
        encode_json({"bad": {1, 2}})


def test_top_level_values() -> None:
    assert encode_json(math.nan) == b"null"
    assert encode_json(-math.inf) == b"null"
    assert encode_json("NaN") == b'"NaN"'


_leaf = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**6), 10**6),
    st.booleans(),
    st.none(),
    st.text(alphabet=st.sampled_from(list('aN"\\I-nfity:,[]{} é')), max_size=12),
)
_value = st.recursive(
    _leaf,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12,
)


@settings(max_examples=200, deadline=None)
@given(_value)
def test_matches_reference_for_any_message(value: Any) -> None:
    assert _strict_loads(encode_json(value)) == _reference(value)


def test_the_spliced_vehicle_model_is_the_encoded_scene_byte_for_byte() -> None:
    """TickLogger sends /vehicle/model encoded once with the timestamp spliced in: the very
    bytes encode_json(vehicle_model(t)) gives."""
    from station.logging.encoding import encode_json
    from station.logging.foxglove_messages import vehicle_model
    from station.telemetry import TickLogger

    class _Log:
        def add_channel(self, topic: str, schema: object) -> int:
            return 0

    logger = TickLogger(_Log(), ["t1"], "fsmc", 0)
    for t in (0, 1, 999_999_999, 1_000_000_000, 1_766_000_000_123_456_789):
        assert encode_json(logger._model_message(t)) == encode_json(vehicle_model(t))
