"""Resolve the docstrings' cross-references the way Python resolves the names (issue 27).

The docstrings were written for Sphinx before any site existed: they name objects as their
module sees them (``:class:`ReducedDynamics``` in a module that imports it,
``:func:`hybrid_pin.poses.pose_to_u``` through a package's re-export). On a missing reference
this handler imports the target — dotted from the top, or relative to the referencing module
and class — and, when that yields an object with an entry in the reference, links to that entry
(:func:`apigen.owners` says where). A target that resolves to nothing stays a warning, so
``-n -W`` still fails on a name that does not exist. Private modules and names (a component
starting with ``_``) are internals outside the reference: they render as code, unlinked.

Also: ``|x|`` in a docstring means an absolute value, not a substitution (escaped here outside
literals and tables); a data or property docstring is prose, not napoleon's ``type: text``.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import re
from pathlib import Path
from typing import Any

import apigen

_DOCUMENTED: dict[int, str] = {}


def _documented() -> dict[int, str]:
    """``id(object)`` -> its full documented name, for every entry of the reference."""
    if not _DOCUMENTED:
        for key, module in apigen.owners().items():
            for name in apigen.exports(module):
                obj = getattr(importlib.import_module(module), name)
                if id(obj) == key:
                    _DOCUMENTED[key] = f"{module}.{name}"
    return _DOCUMENTED


def _lookup(path: str) -> Any:
    """The object at a dotted ``path`` (module prefix imported, the rest by attribute)."""
    parts = path.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:cut]))
        except (ImportError, ValueError):  # ValueError: an empty name (".x")
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise LookupError(path)


def _candidates(target: str, module: str | None, cls: str | None) -> list[str]:
    out = [target]
    if module:
        if cls:
            out.append(f"{module}.{cls}.{target}")
        out.append(f"{module}.{target}")
        if "." in module:  # a package's name seen from one of its modules
            out.append(f"{module.rsplit('.', 1)[0]}.{target}")
    return out


@functools.cache
def resolve(target: str, module: str | None, cls: str | None) -> str | None:
    """The documented full name that ``target`` means, seen from ``module``/``cls`` (once per
    target and place: the package does not change during a build)."""
    documented = _documented()
    for path in _candidates(target, module, cls):
        try:
            obj = _lookup(path)
        except (LookupError, AttributeError):
            continue
        if id(obj) in documented:
            return documented[id(obj)]
        # a method or attribute of a documented class: Class.member
        head, _, member = path.rpartition(".")
        try:
            owner = _lookup(head)
        except (LookupError, AttributeError):
            continue
        if inspect.isclass(owner):  # the documented class in its MRO that defines member
            for klass in owner.__mro__:
                if member in vars(klass) and id(klass) in documented:
                    return f"{documented[id(klass)]}.{member}"
            if id(owner) in documented:
                return f"{documented[id(owner)]}.{member}"
        if inspect.ismodule(obj) and obj.__name__ in apigen.public_modules():
            return obj.__name__
    # a bare name seen from nowhere (a summary table has no current module): the one
    # documented object of that name, if it is one
    head, _, rest = target.partition(".")
    hits = {full for full in documented.values() if full.rsplit(".", 1)[-1] == head}
    if len(hits) == 1:
        full = hits.pop()
        return f"{full}.{rest}" if rest else full
    if not rest:  # a method named alone: the one documented class that has it
        owners = _classes_with(head)
        if len(owners) == 1:
            return f"{owners[0]}.{head}"
    return None


@functools.cache
def _classes_with(member: str) -> tuple[str, ...]:
    """Documented classes (full names) that define ``member`` themselves."""
    out = []
    for key, full in _documented().items():
        module, _, name = full.rpartition(".")
        obj = getattr(importlib.import_module(module), name)
        if id(obj) == key and inspect.isclass(obj) and member in vars(obj):
            out.append(full)
    return tuple(out)


#: targets that name an existing object outside every ``__all__`` (rendered unlinked); the
#: docs test reports them
UNEXPORTED: set[str] = set()


@functools.cache
def _exists(target: str, module: str | None, cls: str | None) -> bool:
    head = target.split(".", 1)[0]
    if head and any(head in vars(importlib.import_module(m)) for m in apigen.public_modules()):
        return True  # a module-level name of the package (seen from a summary table)
    if head and _classes_with(head):
        return True  # a method named alone that several classes define
    for path in _candidates(target, module, cls):
        if not path.startswith("hybrid_pin"):
            continue
        try:
            _lookup(path)
        except (LookupError, AttributeError):
            continue
        return True
    return False


def on_missing_reference(app, env, node, contnode):  # noqa: ANN001, ANN201 - Sphinx's hook
    """Link a reference Python can resolve; render a private one as code."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"]
    if any(part.startswith("_") and not part.startswith("__") for part in target.split(".")):
        return contnode  # an internal: shown as code, never a link
    full = resolve(target, node.get("py:module"), node.get("py:class"))
    if full is None:
        if _exists(target, node.get("py:module"), node.get("py:class")):
            UNEXPORTED.add(target)
            return contnode  # a real name of the package outside every __all__: code, unlinked
        return None
    if full == target:
        return None
    domain = env.domains["py"]
    for role in (node["reftype"], "obj"):
        ref = domain.resolve_xref(env, node["refdoc"], app.builder, role, full, node, contnode)
        if ref is not None:
            return ref
    return None


_LITERAL = re.compile(r"(``.+?``|`[^`]+`_?)")
_TABLE_LINE = re.compile(r"^\s*(\+[-=+]+\+|\|.*\|)\s*$")


def escape_bars(lines: list[str]) -> None:
    """``|x|`` outside literals, literal blocks and table lines -> ``\\|x\\|`` (in place)."""
    block_indent: int | None = None  # indentation of the paragraph that opened a ``::`` block
    opened = False
    for i, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if block_indent is not None:
            if not line.strip() or indent > block_indent:
                continue
            block_indent = None
        if opened and line.strip():
            opened = False
        if line.rstrip().endswith("::") or re.match(r"\s*\.\. (code-block|code|math)::", line):
            block_indent, opened = indent, True
        if "|" not in line or _TABLE_LINE.match(line):
            continue
        parts = _LITERAL.split(line)
        lines[i] = "".join(p if k % 2 else p.replace("|", "\\|") for k, p in enumerate(parts))


def on_process_docstring(app, what, name, obj, options, lines):  # noqa: ANN001, ANN201
    """Escape absolute-value bars before napoleon and docutils read the docstring."""
    escape_bars(lines)


def plain_attribute_docstrings() -> None:
    """Napoleon reads ``text: more`` on a data or property docstring as ``type: description``;
    ours are prose (the type is the annotation), so keep the whole text as the description."""
    from sphinx.ext.napoleon.docstring import GoogleDocstring

    def _consume_inline_attribute(self):  # noqa: ANN001, ANN202
        return "", self.__class__(self._consume_to_end(), self._config).lines()

    GoogleDocstring._consume_inline_attribute = _consume_inline_attribute


def write_unexported(app, exception) -> None:  # noqa: ANN001
    """List the unlinked real names in ``<outdir>/unexported_refs.txt`` (for their owners)."""
    if exception is None:
        (Path(app.outdir) / "unexported_refs.txt").write_text(
            "".join(f"{name}\n" for name in sorted(UNEXPORTED)), encoding="utf-8")


def setup(app) -> dict[str, Any]:  # noqa: ANN001
    plain_attribute_docstrings()
    app.connect("build-finished", write_unexported)
    app.connect("missing-reference", on_missing_reference)
    app.connect("autodoc-process-docstring", on_process_docstring, priority=100)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
