"""The parameters of a design study: one varied field of the description each.

A parameter is a path into the base description (:mod:`hybrid_pin.study.paths`) and either a
range (low, high; with a count on a grid), a list of values, a distribution (uniform
low/high, normal mean/std; for lhs/random sampling), or an expression of other parameters
(``expr``: a derived parameter, :mod:`hybrid_pin.study.derived`). The path is checked against
the base at load: it must end at a number the base holds, or at a field the description
format has but the base leaves at its default (checked by the description's own reader).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hybrid_pin.exceptions import SpecError, StudyError, short_repr
from hybrid_pin.spec import check_name, spec_from_dict
from hybrid_pin.study.expressions import parse_expression
from hybrid_pin.study.paths import (
    PathStep,
    first_missing,
    parse_path,
    plain_copy,
    resolve_path,
    set_path,
)

#: numbers set at a path the base leaves out: if the description refuses each of them at that
#: very field, the field does not hold a number (gravity, an rpy vector, an origin mapping)
TRIAL_VALUES = (1.0, 0.37, -0.37)

__all__ = ["TRIAL_VALUES", "Parameter", "parse_parameter", "check_default_field", "check_fields",
           "number_field", "integer_field"]


@dataclass(frozen=True)
class Parameter:
    """One varied field: ``path`` into the description; a range (low, high, count), a list of
    ``values`` or a ``distribution`` (type, a, b: uniform low/high or normal mean/std)."""

    name: str
    path: str
    steps: tuple[PathStep, ...]
    base_value: float | None  # None: the base leaves the field at its default
    low: float | None = None
    high: float | None = None
    count: int | None = None
    values: tuple[float, ...] | None = None
    distribution: tuple[str, float, float] | None = None
    expr: str | None = None  # a derived parameter's formula (not sampled)

    def representative(self) -> float | None:
        """A value of the parameter for checking formulas at load: the base's, else the low
        end, the first value or the distribution's first number (None for a derived one)."""
        if self.base_value is not None:
            return self.base_value
        if self.low is not None:
            return self.low
        if self.values:
            return self.values[0]
        return self.distribution[1] if self.distribution else None


def check_fields(obj: Any, allowed: set[str], fld: str, required: tuple[str, ...] = ()) -> dict:
    """``obj`` as a mapping of only ``allowed`` keys, ``required`` ones present (else StudyError)."""
    if not isinstance(obj, dict):
        raise StudyError(fld, obj, "a mapping")
    unknown = [k for k in obj if not isinstance(k, str) or k not in allowed]
    if unknown:
        key = unknown[0]
        raise StudyError(f"{fld}.{short_repr(key, 60) if not isinstance(key, str) else key}",
                         obj[key], f"one of the fields {sorted(allowed)}")
    for key in required:
        if key not in obj:
            raise StudyError(f"{fld}.{key}", None, "a value (required)")
    return obj


def number_field(obj: Any, fld: str, low: float = -1e9, high: float = 1e9) -> float:
    """``obj`` as a float in [low, high] (StudyError naming ``fld`` otherwise; a bool is not a number)."""
    if isinstance(obj, bool) or not isinstance(obj, (int, float)) or not low <= obj <= high:
        raise StudyError(fld, obj, f"a finite number in [{low:g}, {high:g}]")
    return float(obj)


def integer_field(obj: Any, fld: str, low: int, high: int) -> int:
    """``obj`` as an int in [low, high] (StudyError naming ``fld`` otherwise; a bool is not a number)."""
    if isinstance(obj, bool) or not isinstance(obj, int) or not low <= obj <= high:
        raise StudyError(fld, obj, f"an integer in [{low}, {high}]")
    return int(obj)


def parse_parameter(raw: Any, i: int, base: dict[str, Any]) -> Parameter:
    """Parameter ``i`` of a study file, checked against the ``base`` description.

    Raises StudyError naming ``parameters[i]`` and the field.
    """
    fld = f"parameters[{i}]"
    raw = check_fields(raw, {"name", "path", "range", "count", "values", "distribution", "expr"},
                       fld, ("path",))
    steps = parse_path(raw["path"], f"{fld}.path")
    base_value = resolve_path(base, steps, raw["path"], f"{fld}.path", missing_ok=True)
    name = check_name(raw.get("name", raw["path"]), f"{fld}.name")
    given = [k for k in ("range", "values", "distribution", "expr") if k in raw]
    if len(given) != 1:
        raise StudyError(fld, sorted(raw), "exactly one of range (with count), values, "
                         "distribution or expr")
    kw: dict[str, Any] = {}
    if "range" in raw:
        rng = raw["range"]
        if not isinstance(rng, list) or len(rng) != 2:
            raise StudyError(f"{fld}.range", rng, "[low, high]")
        lo, hi = (number_field(v, f"{fld}.range") for v in rng)
        if not lo < hi:
            raise StudyError(f"{fld}.range", rng, "low < high")
        kw.update(low=lo, high=hi)
        if "count" in raw:
            kw["count"] = integer_field(raw["count"], f"{fld}.count", 1, 10_000)
    elif "count" in raw:
        raise StudyError(f"{fld}.count", raw["count"], "a count only beside a range")
    if "values" in raw:
        vals = raw["values"]
        if not isinstance(vals, list) or not 1 <= len(vals) <= 10_000:
            raise StudyError(f"{fld}.values", vals, "a list of 1 to 10000 numbers")
        kw["values"] = tuple(number_field(v, f"{fld}.values[{k}]") for k, v in enumerate(vals))
    if "distribution" in raw:
        d = check_fields(raw["distribution"], {"type", "low", "high", "mean", "std"},
                  f"{fld}.distribution", ("type",))
        kind = d["type"]
        if kind == "uniform":
            a, b = (number_field(d.get(k), f"{fld}.distribution.{k}") for k in ("low", "high"))
            if not a < b:
                raise StudyError(f"{fld}.distribution", d, "low < high")
        elif kind == "normal":
            a = number_field(d.get("mean"), f"{fld}.distribution.mean")
            b = number_field(d.get("std"), f"{fld}.distribution.std", 0.0)
            if not b > 0.0:
                raise StudyError(f"{fld}.distribution.std", b, "a positive number")
        else:
            raise StudyError(f"{fld}.distribution.type", kind, "uniform or normal")
        kw["distribution"] = (kind, a, b)
    if "expr" in raw:
        kw["expr"] = parse_expression(raw["expr"], f"{fld}.expr").text
    if base_value is None:
        check_default_field(base, steps, raw["path"], f"{fld}.path")
    return Parameter(name=name, path=raw["path"], steps=steps, base_value=base_value, **kw)


def check_default_field(base: dict, steps: tuple[PathStep, ...], path: str, fld: str) -> None:
    """A path that the base leaves out must name fields of the description format: each key
    from the first missing one on is set in a copy and the description's own reader says
    whether it knows the key (any other complaint is about the trial value 1.0, which the
    candidates' own values replace)."""
    k = first_missing(base, steps)
    assert k is not None  # resolve_path returned None: some key is missing
    for end in range(k + 1, len(steps) + 1):
        if steps[end - 1].key is None:
            raise StudyError(fld, path, f"{steps[k].key!r} written in the base description: "
                             "it is left at its default there, so there is no element to "
                             "select in it")
        trial = plain_copy(base)
        set_path(trial, steps[:end], 1.0, path, fld)
        try:
            spec_from_dict(trial, source="study parameter check")
        except SpecError as exc:
            if exc.expected.startswith("a known key"):
                raise StudyError(fld, path, f"a field of the description format: {exc.field} "
                                 f"is not one ({exc.expected})") from None
    refusals = []
    for value in TRIAL_VALUES:  # a field that takes no number at all (a vector, a mapping)
        trial = plain_copy(base)
        set_path(trial, steps, value, path, fld)
        try:
            spec_from_dict(trial, source="study parameter check")
        except SpecError as exc:
            if exc.value == value and not isinstance(exc.value, bool):
                refusals.append(exc)
                continue
        break
    if len(refusals) == len(TRIAL_VALUES):
        first = refusals[0]
        raise StudyError(fld, path, f"a field that holds a number: the description refuses "
                         f"every number there ({first.field}: expected {first.expected})")
