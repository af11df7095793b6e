"""Derived parameters of a study: split from the sampled ones, ordered, valued per candidate.

The formulas and their evaluator are :mod:`hybrid_pin.study.expressions`; here the study's
parameters are split into the sampled ones and the derived ones (in dependency order), the
formulas are checked at the sampled parameters' representative values (the base description's
value, else the low end / first value) when the study is loaded, and each candidate's derived
values are computed from its sampled ones.
"""

from __future__ import annotations

from collections.abc import Sequence

from hybrid_pin.exceptions import StudyError
from hybrid_pin.study.expressions import evaluate_expression, order_derived, parse_expression
from hybrid_pin.study.parameters import Parameter

__all__ = ["derived_values", "split_derived"]


def split_derived(parameters: Sequence[Parameter]
                  ) -> tuple[tuple[Parameter, ...], tuple[Parameter, ...], tuple[str, ...]]:
    """(sampled, derived in dependency order, the derived ones' fields ``parameters[k].expr``),
    the formulas checked (names, cycles, a finite value at the representative values).

    Raises:
        StudyError: naming ``parameters[k].expr`` (or ``parameters`` when none is sampled).
    """
    sampled = tuple(p for p in parameters if p.expr is None)
    fields = {p.name: f"parameters[{k}].expr" for k, p in enumerate(parameters)
              if p.expr is not None}
    derived = {p.name: p for p in parameters if p.expr is not None}
    if not sampled:
        raise StudyError("parameters", sorted(derived), "at least one sampled parameter (a "
                         "range, values or a distribution) for the formulas to follow")
    exprs = {n: parse_expression(p.expr, fields[n]) for n, p in derived.items()}
    order = order_derived(exprs, [p.name for p in sampled], fields)
    ordered = tuple(derived[n] for n in order)
    names = tuple(fields[n] for n in order)
    values = {p.name: p.representative() for p in sampled}
    derived_values(sampled, ordered, names, [v if v is not None else 0.0
                                             for v in values.values()], "")
    return sampled, ordered, names


def derived_values(sampled: Sequence[Parameter], derived: Sequence[Parameter],
                   fields: Sequence[str], sampled_values: Sequence[float],
                   where: str) -> tuple[float, ...]:
    """The derived parameters' values (in the order of ``derived``) for one candidate.

    Args:
        sampled: the sampled parameters; derived: the derived ones in dependency order and
            ``fields`` their study fields (:func:`split_derived`).
        sampled_values: the sampled parameters' values, in their order.
        where: the candidate, for the messages (``"candidate 12"``; empty at load).

    Raises:
        StudyError: a formula without a finite value there (naming its field and ``where``).
    """
    values = dict(zip((p.name for p in sampled), map(float, sampled_values), strict=True))
    for p, fld in zip(derived, fields, strict=True):
        assert p.expr is not None
        try:
            values[p.name] = evaluate_expression(parse_expression(p.expr, fld), values, fld)
        except StudyError as exc:
            if where:
                raise StudyError(exc.field, exc.value, f"{exc.expected} ({where})") from None
            raise
    return tuple(values[p.name] for p in derived)
