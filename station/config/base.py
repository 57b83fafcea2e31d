"""Loading TOML configuration into frozen, validated models, with errors a person can act on.

Every configuration model derives from :class:`ConfigModel`: frozen, unknown keys rejected,
NaN and infinity rejected (fields that must not accept a quoted number declare themselves
strict). :func:`load_model` reads a
file once and raises :class:`ConfigError` naming the file, the key, the value and what was
expected.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

ModelT = TypeVar("ModelT", bound=BaseModel)


class ConfigError(ValueError):
    """A configuration file is wrong. ``str()`` is one line per problem, each naming
    file, key, value and what was expected."""

    def __init__(
        self, path: Path | str, problems: list[tuple[str, Any, str]], options: dict[str, str] | None = None
    ) -> None:
        self.path = Path(path)
        self.problems = problems  # (dotted key, offending value, what was expected)
        # top-level keys whose value was typed on the command line -> the option that set it
        self.options = dict(options or {})
        super().__init__(self._format())

    def _format(self) -> str:
        lines = []
        for key, value, expected in self.problems:
            shown = _short_repr(value)
            if not key.isprintable():  # a key with control characters must not break the one-line form
                key = repr(key)
            option = self.options.get(key.split(".")[0].split("[")[0]) if key else None
            if option is not None:  # the value came from the command line, not from the file
                lines.append(f"command line: {option} {shown} (station key {key}): {expected}")
            else:
                lines.append(f"{self.path}: {key or '<file>'} = {shown}: {expected}")
        return "\n".join(lines)

    def from_options(self, options: dict[str, str]) -> ConfigError:
        """The same problems, those on ``options``' keys blamed on the command line."""
        return ConfigError(self.path, self.problems, {**self.options, **options})

    @property
    def first_line(self) -> str:
        return str(self).splitlines()[0]


_EMBEDDED = re.compile(r"^([A-Za-z_][\w.\[\]]*) = (.*?): (.*)$", re.DOTALL)


class _Shown(str):
    """A value already formatted by the validator that reported it."""

    def __repr__(self) -> str:
        return str(self)


def _short_repr(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _reject_non_finite(value: Any, key: str, problems: list[tuple[str, Any, str]]) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        problems.append((key, value, "expected a finite number"))
    elif isinstance(value, dict):
        for k, v in value.items():
            _reject_non_finite(v, f"{key}.{k}" if key else str(k), problems)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _reject_non_finite(v, f"{key}[{i}]", problems)


class ConfigModel(BaseModel):
    """Base of every configuration model: frozen, unknown keys rejected, finite numbers only."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, validate_default=True)


def _location(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _value_at(data: Any, loc: tuple[int | str, ...]) -> Any:
    for part in loc:
        try:
            data = data[part]
        except (KeyError, IndexError, TypeError):
            return _Shown("<missing>")
    return data


def errors_from_validation(data: Any, exc: ValidationError) -> list[tuple[str, Any, str]]:
    problems = []
    for err in exc.errors(include_url=False):
        loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-")))
        # pydantic puts union/tagged members into loc; keep only keys that exist in the data
        clean: list[int | str] = []
        node = data
        for part in loc:
            if isinstance(node, dict) and part in node:
                clean.append(part)
                node = node[part]
            elif isinstance(node, list) and isinstance(part, int) and part < len(node):
                clean.append(part)
                node = node[part]
            elif part == loc[-1] and (err["type"] in ("missing", "extra_forbidden") or len(loc) == 1):
                # a required key, an unknown one, or a top-level default that fails its validator
                clean.append(part)
        key = _location(tuple(clean))
        if err["type"] == "extra_forbidden":
            expected = "unknown key: not one of the keys this section accepts"
        elif err["type"] == "missing":
            expected = "required key is missing"
        else:
            msg = err["msg"].removeprefix("Value error, ")
            expected = msg[:1].lower() + msg[1:]
        value = _Shown("<missing>") if err["type"] == "missing" else _value_at(data, tuple(clean))
        # Cross-field validators say "key.path = value: expected ..." themselves.
        embedded = _EMBEDDED.match(expected)
        if embedded:
            inner, shown, expected = embedded.groups()
            key = f"{key}.{inner}" if key else inner
            value = _Shown(shown)
        problems.append((key, value, expected))
    return problems


def read_toml(path: Path | str) -> dict[str, Any]:
    """Parse a TOML file, turning I/O and syntax problems into ConfigError."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(path, [("", str(path), "file does not exist")]) from None
    except IsADirectoryError:
        raise ConfigError(path, [("", str(path), "expected a TOML file, found a directory")]) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, [("", _Shown("<TOML>"), f"expected valid TOML: {exc}")]) from None
    except UnicodeDecodeError as exc:  # a binary file (an MCAP log, an image, ...) given as a config
        raise ConfigError(path, [("", _Shown(f"<byte 0x{exc.object[exc.start]:02x} at offset {exc.start}>"),
                                  "expected a TOML text file (UTF-8); this looks like a binary file")]) from None
    except PermissionError:
        raise ConfigError(path, [("", str(path), "cannot read the file: permission denied")]) from None
    except OSError as exc:
        raise ConfigError(path, [("", str(path), f"cannot read the file: {exc.strerror or exc}")]) from None
    problems: list[tuple[str, Any, str]] = []
    _reject_non_finite(data, "", problems)
    if problems:
        raise ConfigError(path, problems)
    return data


def validate_data(model: type[ModelT], data: dict[str, Any], path: Path | str, **context: Any) -> ModelT:
    """Validate already-parsed data against ``model``; errors name ``path``."""
    try:
        return model.model_validate(data, context={"path": Path(path), **context})
    except ValidationError as exc:
        raise ConfigError(path, errors_from_validation(data, exc)) from None


def load_model(model: type[ModelT], path: Path | str, **context: Any) -> ModelT:
    """Read ``path`` (TOML) and validate it against ``model``. Raises ConfigError."""
    return validate_data(model, read_toml(path), path, **context)
