"""positional_maker: the hot paths' cheaper constructor of frozen, slotted dataclasses builds
the very object the dataclass's own __init__ builds."""

from __future__ import annotations

import dataclasses
import math

import pytest

from drivers.messages import Health, Measurement, ThrusterCommands, positional_maker
from station.estimator import EstimatedState
from station.loop import Actuation, Gated, TickResult


@pytest.mark.parametrize("cls", [Measurement, Health, ThrusterCommands, EstimatedState, TickResult, Actuation, Gated])
def test_the_same_object_as_init(cls: type) -> None:
    fields = dataclasses.fields(cls)
    values = [f"v{i}" if i % 2 else float(i) for i in range(len(fields))]
    made = positional_maker(cls)(*values)
    assert type(made) is cls
    assert made == cls(*values)
    assert [getattr(made, f.name) for f in fields] == values
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(made, fields[0].name, 1.0)


def test_measurement_with_nan_and_every_field() -> None:
    values = (1.0, 0.5, math.nan, 0.1, -0.0, 0.0, 0.5, 0.45, (0.1, 0.2, 0.3), True, 3.0, 0.4, True, "sim")
    values += (math.nan,) * (len(dataclasses.fields(Measurement)) - len(values))  # any later fields (sample times)
    made = positional_maker(Measurement)(*values)
    assert repr(made) == repr(Measurement(*values))
    assert math.copysign(1.0, made.pitch_rad) == -1.0


def test_refuses_what_it_cannot_build() -> None:
    @dataclasses.dataclass
    class Plain:
        x: float

    @dataclasses.dataclass(frozen=True, slots=True)
    class Post:
        x: float

        def __post_init__(self) -> None:
            pass

    for cls in (Plain, Post, int):
        with pytest.raises(TypeError):
            positional_maker(cls)
