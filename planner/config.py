"""TOML problem files validated into frozen dataclasses.

Every field is type-checked; unknown keys, missing keys, wrong types, NaN and
out-of-range values are errors that name the file and the key. Keys ending in
``_deg`` are given in degrees and converted to radians into the field named
without the suffix.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from pathlib import Path

from planner.errors import FieldError, PlannerError

INT64_MAX = 2**63 - 1  # numpy, CasADi and IPOPT take 64-bit integers at most


def _type_name(tp) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _convert(value, tp, where: str):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, where)
            except PlannerError as exc:
                errors.append(str(exc))
        raise PlannerError(errors[0] if errors else f"{where}: unexpected value {value!r}")
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise PlannerError(f"{where}: expected a table, got {type(value).__name__}")
        return build(tp, value, where)
    if origin is tuple:
        if not isinstance(value, list):
            raise PlannerError(f"{where}: expected an array, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise PlannerError(f"{where}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if origin is typing.Literal:
        if value not in args:
            raise PlannerError(f"{where}: expected one of {', '.join(map(repr, args))}, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise PlannerError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise PlannerError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise PlannerError(f"{where}: expected an integer, got {value!r}")
        if abs(value) > INT64_MAX:
            raise PlannerError(
                f"{where}: expected an integer within +-{INT64_MAX}, got one of {len(str(value))} digits"
            )
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise PlannerError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise PlannerError(f"{where}: expected a string, got {value!r}")
        return value
    raise PlannerError(f"{where}: unsupported field type {_type_name(tp)}")


def _is_configuration(name: str, tp) -> bool:
    """A joint configuration field (``q_i``, ``q_f``, ``q0``: a tuple of floats), which
    problem files give in degrees (``q_i_deg``)."""
    return name.startswith("q") and typing.get_origin(tp) is tuple and float in typing.get_args(tp)


def _deg_to_rad(value):
    if isinstance(value, list):
        return [_deg_to_rad(v) for v in value]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return math.radians(value)
    return value


def _range(lo, hi) -> str:
    """Inclusive bounds for a message: '[lo, hi]', or '>= lo' / '<= hi' when one is open."""
    if hi is None:
        return f"(expected >= {lo})"
    if lo is None:
        return f"(expected <= {hi})"
    return f"[{lo}, {hi}]"


def build(cls, data: dict, where: str):
    """Build dataclass ``cls`` from a TOML table; ``where`` prefixes error messages.

    A field may carry ``metadata={"min": x, "max": y}`` (inclusive bounds, applied to
    numbers and to every element of a tuple of numbers).
    """
    if not isinstance(data, dict):  # e.g. `limits = 5` where a [limits] table belongs
        raise PlannerError(f"{where}: expected a table, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    # a field with metadata {"internal": True} is filled in by the code, never read from a file
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    values = {}
    for key, raw in data.items():
        name = key[: -len("_deg")] if key.endswith("_deg") and key[: -len("_deg")] in fields else key
        if name not in fields:
            allowed = ", ".join(sorted(fields))
            raise PlannerError(f"{where}: unknown key '{key}' (allowed: {allowed})")
        if name in values:
            raise PlannerError(f"{where}: '{key}' given twice (with and without _deg)")
        at = f"{where}.{key}" if where else key
        try:
            val = _deg_to_rad(raw) if key != name else raw
            conv = _convert(val, hints[name], at)
        except OverflowError:  # an integer beyond a double's range (TOML integers are unbounded)
            raise PlannerError(f"{at}: a number beyond +-1.8e308; expected {_type_name(hints[name])}") from None
        lo, hi = fields[name].metadata.get("min"), fields[name].metadata.get("max")
        for v in conv if isinstance(conv, tuple) else (conv,):
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                if (lo is not None and v < lo) or (hi is not None and v > hi):
                    if key != name:  # a _deg key: its bounds in degrees too
                        lo, hi = (None if b is None else float(f"{math.degrees(b):.6g}") for b in (lo, hi))
                    raise PlannerError(f"{where}.{key}: {raw!r} out of range {_range(lo, hi)}")
        values[name] = conv
    missing = [
        n
        for n, f in fields.items()
        if n not in values and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    if missing:  # a configuration is usually given in degrees: say so (the file may have meant NAME_deg)
        shown = [f"{n} (or {n}_deg)" if _is_configuration(n, hints[n]) else n for n in missing]
        raise PlannerError(f"{where}: missing key(s) {', '.join(shown)}")
    try:
        return cls(**values)
    except FieldError as exc:
        raise PlannerError(f"{where}.{exc.key}: {exc.message}") from None
    except PlannerError:
        raise
    except (TypeError, ValueError) as exc:
        raise PlannerError(f"{where}: {exc}") from None


def read_toml(path: str | Path) -> dict:
    """Parse a TOML file; a syntax error becomes a one-line PlannerError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise PlannerError(f"{path}: file not found")
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise PlannerError(f"{path}: malformed TOML: {exc}") from None
    except RecursionError:  # tomllib parses nested arrays and tables recursively
        raise PlannerError(f"{path}: arrays or tables nested too deep") from None
    except UnicodeDecodeError as exc:
        raise PlannerError(f"{path}: not UTF-8 text (TOML files are UTF-8): byte {exc.start}") from None
    except ValueError as exc:  # Python's int() limit: an integer of more than 4300 digits
        raise PlannerError(f"{path}: malformed TOML: {str(exc).splitlines()[0]}") from None
    except OSError as exc:
        raise PlannerError(f"{path}: cannot read: {exc.strerror or exc}") from None
