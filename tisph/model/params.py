"""Scene parameters: declared once with default, unit, allowed range and help; parsed and validated.

Every bad value raises `InputError` with one line naming the parameter and what is allowed; the command
line turns that into exit code 2 before anything is written.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field


class InputError(ValueError):
    """Bad user input: one line naming the parameter and its allowed range (exit code 2)."""


@dataclass(frozen=True)
class Param:
    name: str
    default: object
    unit: str
    help: str
    lo: float | None = None  # inclusive bounds for numbers
    hi: float | None = None
    choices: tuple = ()
    live: bool = False  # may change between steps while running (hot-swappable)

    @property
    def kind(self):
        return type(self.default)

    def allowed(self) -> str:
        if self.choices:
            return "one of " + ", ".join(map(str, self.choices))
        if self.kind is bool:
            return "true or false"
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"a {'whole ' if self.kind is int else ''}number in [{lo}, {hi}]"

    def parse(self, value):
        """Convert a string (or number) to this parameter's type and check its range."""
        bad = InputError(f"parameter '{self.name}' = {value!r} is invalid: allowed {self.allowed()}")
        if self.kind is bool:
            if isinstance(value, bool):
                return value
            text = str(value).strip().lower()
            if text not in ("true", "false", "1", "0", "yes", "no"):
                raise bad
            return text in ("true", "1", "yes")
        if self.kind is str:
            if str(value) not in self.choices:
                raise bad
            return str(value)
        try:
            number = self.kind(float(value)) if self.kind is int else float(value)
        except (TypeError, ValueError):
            raise bad from None
        if self.kind is int and float(value) != number:
            raise bad
        if not math.isfinite(number):
            raise bad
        if (self.lo is not None and number < self.lo) or (self.hi is not None and number > self.hi):
            raise bad
        return number


@dataclass(frozen=True)
class ParamSet:
    """An ordered set of parameters with lookup, defaults and validation of overrides."""

    params: tuple[Param, ...]
    by_name: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "by_name", {p.name: p for p in self.params})

    def resolve(self, overrides: dict) -> dict:
        values = {p.name: p.default for p in self.params}
        for key, raw in overrides.items():
            if key not in self.by_name:
                known = ", ".join(self.by_name)
                raise InputError(f"unknown parameter '{key}': this scene takes {known}")
            values[key] = self.by_name[key].parse(raw)
        return values


RES_RANGE = (2, 400)  # --res: particles per reference length; fractional allowed (PySPH's rod case: R/dx = 12.5)


def parse_res(value, per: str = "reference length"):
    """--res (a number, a numeric string from the command line) checked against RES_RANGE: an int when it is
    whole (so res 10 gives the same dx and prints as 10, not 10.0), else a float. Raises InputError."""
    lo, hi = RES_RANGE
    bad = InputError(f"--res {value}: allowed a number of particles per {per} in [{lo}, {hi}]")
    if isinstance(value, bool):
        raise bad
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise bad from None
    if not lo <= number <= hi:  # also rejects nan and inf
        raise bad
    return int(number) if number.is_integer() else number


def parse_assignments(items) -> dict:
    """Turn ['Ca=0.3', 'Re=1'] into {'Ca': '0.3', 'Re': '1'}."""
    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--set expects KEY=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out
