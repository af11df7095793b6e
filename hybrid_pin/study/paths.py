"""Parameter paths into an arm description: ``loops[boom_cyl].lk1.joint.origin.xyz[0]``.

A path is a chain of keys separated by dots, each key optionally followed by selectors in
brackets: ``[3]`` is an index into a list, ``[boom_cyl]`` the element of a list of mappings
whose ``name`` is ``boom_cyl`` (links, loops). The path must end at a number (not a boolean) of
the base description, or at a field the description format has but the base leaves at its
default (``limits.effort`` of a joint written without limits): a typo (``orgin``) is an error
before any work rather than a silently ignored key.

The description is copied as plain data (:func:`plain_copy`: dicts, lists, strings, numbers)
before a value is set: YAML aliases become separate copies, so setting one field never changes
another that shared its anchor, and the base is never modified.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from hybrid_pin.exceptions import StudyError

__all__ = ["PathStep", "parse_path", "resolve_path", "resolved_field", "field_text", "set_path",
           "plain_copy", "first_missing"]

#: a key of a mapping (the description's field names)
_KEY = r"[A-Za-z_][A-Za-z0-9_\-]*"
_KEY_AT = re.compile(_KEY)
#: longest path accepted [characters]
MAX_PATH_CHARS = 512


@dataclass(frozen=True)
class PathStep:
    """One step of a path: a mapping key (``key``), a list index (``index``) or the list
    element named ``name``."""

    key: str | None = None
    index: int | None = None
    name: str | None = None

    def text(self) -> str:
        if self.key is not None:
            return self.key
        return f"[{self.index}]" if self.index is not None else f"[{self.name}]"


def parse_path(path: Any, field: str) -> tuple[PathStep, ...]:
    """The steps of ``path``.

    Raises:
        StudyError: not a string of the grammar above (naming ``field``).
    """
    expected = ("a path such as loops[boom_cyl].lk1.joint.origin.xyz[0] (keys separated by "
                "dots, [index] or [name] selectors)")
    if not isinstance(path, str) or not path or len(path) > MAX_PATH_CHARS:
        raise StudyError(field, path, expected)
    steps: list[PathStep] = []
    pos, n = 0, len(path)
    while pos < n:  # KEY then [selector]s, segments joined by dots (a [name] may hold dots)
        m = _KEY_AT.match(path, pos)
        if m is None:
            raise StudyError(field, path, expected + f" (bad segment at character {pos + 1})")
        steps.append(PathStep(key=m.group(0)))
        pos = m.end()
        while pos < n and path[pos] == "[":
            close = path.find("]", pos)
            sel = path[pos + 1:close].strip() if close > pos else ""
            if not sel or "[" in sel:
                raise StudyError(field, path, expected + f" (bad selector at character "
                                 f"{pos + 1})")
            if re.fullmatch(r"-?\d+", sel):
                steps.append(PathStep(index=int(sel)))
            else:
                steps.append(PathStep(name=sel))
            pos = close + 1
        if pos < n:
            if path[pos] != "." or pos + 1 == n:
                raise StudyError(field, path, expected + f" (bad segment at character "
                                 f"{pos + 1})")
            pos += 1
    return tuple(steps)


def _step_into(node: Any, step: PathStep, done: str, path: str, field: str) -> Any:
    """The child of ``node`` that ``step`` names (errors name the part of the path that
    failed and what was there)."""
    where = done or "the description"
    if step.key is not None:
        if not isinstance(node, dict):
            raise StudyError(field, path, f"a path through mappings: {where} is a "
                             f"{type(node).__name__}, it has no field {step.key!r}")
        if step.key not in node:
            raise StudyError(field, path, f"a field of the base description: {where} has no "
                             f"field {step.key!r} (it has {sorted(map(str, node))})")
        return node[step.key]
    if not isinstance(node, list):
        raise StudyError(field, path, f"a list before {step.text()}: {where} is a "
                         f"{type(node).__name__}")
    if step.index is not None:
        if not -len(node) <= step.index < len(node):
            raise StudyError(field, path, f"an index into {where}, which has {len(node)} "
                             f"items")
        return node[step.index]
    names = [item.get("name") for item in node if isinstance(item, dict)]
    hits = [item for item in node if isinstance(item, dict) and item.get("name") == step.name]
    if len(hits) != 1:
        found = "no element" if not hits else f"{len(hits)} elements"
        raise StudyError(field, path, f"the name of one element of {where}: {found} named "
                         f"{step.name!r} (names: {[n for n in names if n is not None]})")
    return hits[0]


def resolve_path(data: Any, steps: tuple[PathStep, ...], path: str, field: str,
                 missing_ok: bool = False) -> float | None:
    """The number at ``steps`` in ``data``; with ``missing_ok``, None where a mapping on the way
    lacks the key (a field left at its default: the caller checks that the format has it).

    Raises:
        StudyError: the path names no field of ``data``, or a field that is not a number.
    """
    node, done = data, ""
    for step in steps:
        if missing_ok and step.key is not None and isinstance(node, dict) \
                and step.key not in node:
            return None
        node = _step_into(node, step, done, path, field)
        done = done + ("." if done and step.key is not None else "") + step.text()
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise StudyError(field, path, f"a path to a number: {done} is {type(node).__name__} "
                         f"{node!r:.80}")
    return float(node)


def resolved_field(data: Any, steps: tuple[PathStep, ...], path: str, field: str
                   ) -> tuple[str | int, ...]:
    """The field ``steps`` name in ``data``, spelled one way: mapping keys as strings, list
    elements as their index from 0 (a negative index counted from the end, a ``[name]``
    selector replaced by the element's index). Two paths name the same field exactly when
    their resolved fields are equal. Keys past a mapping that the base leaves out are kept as
    written (nothing there to select by index or name).

    Raises:
        StudyError: a step that names nothing in ``data`` (as :func:`resolve_path`).
    """
    node, done = data, ""
    out: list[str | int] = []
    for step in steps:
        if step.key is not None:
            out.append(step.key)
            if isinstance(node, dict) and step.key not in node:
                node = None  # left at its default: the rest are keys (checked at parse)
                continue
        elif isinstance(node, list):
            if step.index is not None:
                out.append(step.index % len(node) if -len(node) <= step.index < len(node)
                           else step.index)
            else:
                hits = [k for k, item in enumerate(node)
                        if isinstance(item, dict) and item.get("name") == step.name]
                out.append(hits[0] if len(hits) == 1 else step.text())
        else:
            out.append(step.text())
        if node is not None:
            node = _step_into(node, step, done, path, field)
            done = done + ("." if done and step.key is not None else "") + step.text()
    return tuple(out)


def field_text(resolved: tuple[str | int, ...]) -> str:
    """A resolved field (:func:`resolved_field`) as a path: ``loops[0].lk1.joint.origin.xyz[0]``."""
    text = ""
    for part in resolved:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def first_missing(data: Any, steps: tuple[PathStep, ...]) -> int | None:
    """Index of the first key step whose mapping lacks the key (None if all are present or
    the path breaks elsewhere: :func:`resolve_path` reports that)."""
    node = data
    for k, step in enumerate(steps):
        if step.key is not None and isinstance(node, dict) and step.key not in node:
            return k
        try:
            node = _step_into(node, step, "", "", "")
        except StudyError:
            return None
    return None


def set_path(data: Any, steps: tuple[PathStep, ...], value: float, path: str, field: str) -> None:
    """Set the number at ``steps`` in ``data`` (in place) to ``value``; mappings missing on the
    way (fields left at their defaults) are created."""
    node, done = data, ""
    for step in steps[:-1]:
        if step.key is not None and isinstance(node, dict) and step.key not in node:
            node[step.key] = {}
        node = _step_into(node, step, done, path, field)
        done = done + ("." if done and step.key is not None else "") + step.text()
    last = steps[-1]
    if last.key is not None:
        if not isinstance(node, dict):
            _step_into(node, last, done, path, field)  # raises: not a mapping
        node[last.key] = value
    elif last.index is not None:
        _step_into(node, last, done, path, field)  # the index checks
        node[last.index] = value
    else:  # a [name] selector ends the path: it names a mapping, not a number
        raise StudyError(field, path, "a path that ends at a number, not at a named element")


def plain_copy(obj: Any, field: str = "base", depth: int = 0) -> Any:
    """A copy of ``obj`` made of new dicts and lists (YAML aliases become separate copies).

    Raises:
        StudyError: something other than mappings with string keys, lists, strings, numbers,
            booleans and null (a YAML timestamp, say).
    """
    if depth > 64:
        raise StudyError(field, "<nested>", "at most 64 levels of nesting")
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            if not isinstance(k, str):
                raise StudyError(f"{field}.{k!r}", k, "string keys")
            out[k] = plain_copy(v, f"{field}.{k}", depth + 1)
        return out
    if isinstance(obj, list):
        return [plain_copy(v, f"{field}[{i}]", depth + 1) for i, v in enumerate(obj)]
    if obj is None or isinstance(obj, (str, bool, int, float)):
        return obj
    raise StudyError(field, obj, "plain YAML data (mappings, lists, strings, numbers)")
