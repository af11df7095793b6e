"""The formulas of derived parameters: a safe evaluator (``ast``, never ``eval``).

A derived parameter (:mod:`hybrid_pin.study.derived`) is a field of the description that follows
other parameters by a formula.

A study parameter may give ``expr`` instead of a range, values or a distribution::

    - {name: pin_x, path: "loops[boom_cyl].lk1.joint.origin.xyz[0]", range: [0.4, 0.6], count: 3}
    - {name: closed_length, path: "loops[boom_cyl].lk2.joint.origin.xyz[0]",
       expr: "0.8 + 0.5*pin_x"}

It is not sampled: each candidate's value is computed from the values of the other parameters
(sampled or derived, in dependency order) and recorded in the results like theirs.

The expression is read by a small evaluator over Python's :mod:`ast` (never ``eval``): numbers,
``+ - * / **``, unary ``+ -``, parentheses, the names of other parameters, the constants
``pi`` and ``e`` and the functions of :data:`FUNCTIONS`. Everything is checked when the study is
loaded, before any candidate is built: the syntax, unknown names (listing the valid ones),
cycles (naming the parameters on it) and the value at the base description's values; a
candidate whose value is not a finite number is refused naming the parameter and the candidate.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from hybrid_pin.exceptions import StudyError

__all__ = ["CONSTANTS", "FUNCTIONS", "MAX_EXPRESSION_CHARS", "Expression", "evaluate_expression",
           "order_derived", "parse_expression"]

#: the functions an expression may call (name -> function of floats)
FUNCTIONS: dict[str, Callable[..., float]] = {
    "sqrt": math.sqrt, "exp": math.exp, "log": math.log, "log10": math.log10,
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
    "atan": math.atan, "atan2": math.atan2, "hypot": math.hypot, "radians": math.radians,
    "degrees": math.degrees, "abs": abs, "min": min, "max": max, "floor": math.floor,
    "ceil": math.ceil,
}
#: the constants an expression may name
CONSTANTS = {"pi": math.pi, "e": math.e}
#: longest expression [characters] and most syntax nodes (a formula, not a program)
MAX_EXPRESSION_CHARS = 256
MAX_NODES = 200
_BINARY: dict[type, Callable[[float, float], float]] = {
    ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a ** b}
_UNARY: dict[type, Callable[[float], float]] = {ast.UAdd: lambda a: +a, ast.USub: lambda a: -a}
_EXPECTED = ("a formula of numbers, + - * / **, parentheses, other parameters' names, pi, e "
             "and the functions " + ", ".join(sorted(FUNCTIONS)))


@dataclass(frozen=True)
class Expression:
    """A checked expression: its text, its syntax tree and the parameter names it reads."""

    text: str
    tree: ast.expr
    names: frozenset[str]


def parse_expression(text: object, field: str) -> Expression:
    """The checked expression of ``text``.

    Raises:
        StudyError: naming ``field``: not a string, too long, a syntax error, or a construct
            outside the grammar (attributes, subscripts, comparisons, keywords, strings, an
            unknown function: the valid ones are listed).
    """
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise StudyError(field, text, _EXPECTED)
    text = str(text)
    if not text.strip() or len(text) > MAX_EXPRESSION_CHARS:
        raise StudyError(field, text, f"{_EXPECTED}; at most {MAX_EXPRESSION_CHARS} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval").body
    except SyntaxError as exc:
        raise StudyError(field, text, f"{_EXPECTED} (syntax error at character "
                         f"{exc.offset})") from None
    names: set[str] = set()
    nodes = list(ast.walk(tree))
    if len(nodes) > MAX_NODES:
        raise StudyError(field, text, f"{_EXPECTED}; at most {MAX_NODES} terms")
    for node in nodes:
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS \
                    or node.keywords or not node.args:
                what = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
                raise StudyError(field, text, f"a call of one of {sorted(FUNCTIONS)} with "
                                 f"positional arguments (not {what!r})")
        elif isinstance(node, ast.Name):
            if not isinstance(node.ctx, ast.Load):
                raise StudyError(field, text, _EXPECTED)
            if node.id not in CONSTANTS and node.id not in FUNCTIONS:
                names.add(node.id)
        elif isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise StudyError(field, text, f"{_EXPECTED} (not {node.value!r})")
        elif isinstance(node, ast.BinOp):
            if type(node.op) not in _BINARY:
                raise StudyError(field, text, f"{_EXPECTED} (not {type(node.op).__name__})")
        elif isinstance(node, ast.UnaryOp):
            if type(node.op) not in _UNARY:
                raise StudyError(field, text, f"{_EXPECTED} (not {type(node.op).__name__})")
        elif not isinstance(node, (ast.operator, ast.unaryop, ast.expr_context)):
            raise StudyError(field, text, f"{_EXPECTED} (not a {type(node).__name__})")
    return Expression(text, tree, frozenset(names))


def evaluate_expression(expr: Expression, values: Mapping[str, float], field: str) -> float:
    """The value of ``expr`` with the parameters' ``values`` (floats throughout: no huge
    integers).

    Raises:
        StudyError: naming ``field``: a name without a value, a division by zero, a math
            domain error, an overflow or a result that is not a finite number.
    """
    def ev(node: ast.expr) -> float:
        if isinstance(node, ast.Constant):
            assert isinstance(node.value, (int, float))  # (checked by parse_expression)
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            if node.id not in values:
                raise StudyError(field, expr.text, f"names of parameters ({node.id!r} has no "
                                 f"value; parameters: {sorted(values)})")
            return float(values[node.id])
        if isinstance(node, ast.BinOp):
            return _BINARY[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp):
            return _UNARY[type(node.op)](ev(node.operand))
        assert isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
        return float(FUNCTIONS[node.func.id](*[ev(a) for a in node.args]))

    try:
        value = ev(expr.tree)
    except (ZeroDivisionError, OverflowError, ValueError, TypeError) as exc:
        if isinstance(exc, StudyError):
            raise
        raise StudyError(field, expr.text, f"a formula with a finite value at "
                         f"{_shown(values, expr.names)} ({exc})") from None
    if isinstance(value, complex) or not math.isfinite(value):
        raise StudyError(field, expr.text, f"a finite number at {_shown(values, expr.names)} "
                         f"(got {value!r})")
    return float(value)


def _shown(values: Mapping[str, float], names: frozenset[str]) -> str:
    return "{" + ", ".join(f"{n}={values[n]:.6g}" for n in sorted(names) if n in values) + "}"


def order_derived(derived: Mapping[str, Expression], known: Sequence[str],
                  field_of: Mapping[str, str]) -> list[str]:
    """The derived parameters in an order where each follows every parameter it reads.

    Args:
        derived: name -> expression of the derived parameters.
        known: the sampled parameters' names.
        field_of: name -> the study field of its expression (for the messages).

    Raises:
        StudyError: an expression names neither a parameter nor a constant (naming its field
            and listing the valid names), or the expressions form a cycle (naming the
            parameters on it).
    """
    valid = sorted({*known, *derived})
    for name, expr in derived.items():
        unknown = sorted(expr.names - set(valid))
        if unknown:
            raise StudyError(field_of[name], expr.text, f"names of other parameters: "
                             f"{unknown[0]!r} is none of {valid} (constants: {sorted(CONSTANTS)})")
        if name in expr.names:
            raise StudyError(field_of[name], expr.text, f"a formula of other parameters "
                             f"({name!r} reads itself)")
    order: list[str] = []
    state: dict[str, int] = {}  # 1: on the path, 2: done

    def visit(name: str, path: list[str]) -> None:
        if state.get(name) == 2 or name not in derived:
            return
        if state.get(name) == 1:
            cycle = path[path.index(name):] + [name]
            raise StudyError(field_of[name], derived[name].text, "formulas without a cycle "
                             f"(the parameters {' -> '.join(cycle)} follow each other)")
        state[name] = 1
        for dep in sorted(derived[name].names):
            visit(dep, [*path, name])
        state[name] = 2
        order.append(name)

    for name in derived:
        visit(name, [])
    return order
