"""Write the API reference pages from the package's ``__all__`` lists (issue 27).

Every public module of :mod:`hybrid_pin` (no ``_`` in its dotted name, not ``__main__``) gets
one page ``api/<module>.rst``: its docstring, a summary table of every name in its ``__all__``
(the first docstring line of each), and the full entry of the names it *owns*. A name exported
from several modules (a package re-exporting a submodule's function) is owned by the module
that defines it when that module exports it, else by the deepest exporting module, so each
object is described once and every table links to that one entry. New names and new modules
appear without editing a page; :func:`public_names` is what the docs test checks against.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import pkgutil
from collections.abc import Iterator
from pathlib import Path

PACKAGE = "hybrid_pin"


def public_modules() -> list[str]:
    """Dotted names of the package's public modules, sorted (the package itself first)."""
    return list(_walk_modules())


@functools.cache
def _walk_modules() -> tuple[str, ...]:
    """:func:`public_modules`, walked once per process (the cross-reference handler asks for
    them at each missing reference: ~40 % of its time was this walk)."""
    pkg = importlib.import_module(PACKAGE)
    names = [PACKAGE]
    for info in pkgutil.walk_packages(pkg.__path__, PACKAGE + "."):
        parts = info.name.split(".")
        if any(p.startswith("_") for p in parts[1:]):
            continue
        names.append(info.name)
    return tuple(sorted(names, key=lambda n: (n != PACKAGE, n)))


def exports(module: str) -> list[str]:
    """The ``__all__`` of ``module``; without one, the public names it defines itself (its
    classes and functions, and its constants documented with ``#:``), in source order."""
    mod = importlib.import_module(module)
    if hasattr(mod, "__all__"):
        return list(mod.__all__)
    from sphinx.pycode import ModuleAnalyzer

    documented = [n for (cls, n) in ModuleAnalyzer.for_module(module).find_attr_docs() if not cls]
    own = [n for n, obj in vars(mod).items()
           if (inspect.isclass(obj) or inspect.isfunction(obj))
           and getattr(obj, "__module__", None) == module]
    return [n for n in dict.fromkeys(documented + own) if not n.startswith("_")]


def public_names() -> dict[str, list[str]]:
    """Each public module's ``__all__``: the names the reference must show."""
    return {m: exports(m) for m in public_modules()}


def owners() -> dict[int, str]:
    """``id(object)`` -> the module whose page holds its full entry (see the module docstring)."""
    table = public_names()
    exporters: dict[int, list[str]] = {}
    objects: dict[int, object] = {}
    for mod, names in table.items():
        m = importlib.import_module(mod)
        for name in names:
            obj = getattr(m, name)
            if not _documentable(obj):
                continue
            exporters.setdefault(id(obj), []).append(mod)
            objects[id(obj)] = obj
    result = {}
    for key, mods in exporters.items():
        home = getattr(objects[key], "__module__", None)
        result[key] = home if home in mods else max(mods, key=lambda n: (n.count("."), n))
    return result


def _documentable(obj: object) -> bool:
    return inspect.isclass(obj) or inspect.isfunction(obj) or callable(obj)


def data_owner(module: str, name: str) -> str:
    """The module whose source assigns and documents (``#:``) the constant ``name`` that
    ``module`` exports: the exporter whose analyser holds its comment, else ``module``."""
    from sphinx.pycode import ModuleAnalyzer

    obj = getattr(importlib.import_module(module), name)
    candidates = [m for m, names in public_names().items()
                  if name in names and getattr(importlib.import_module(m), name) is obj]
    for cand in sorted(candidates, key=lambda n: (-n.count("."), n)):
        try:
            docs = ModuleAnalyzer.for_module(cand).find_attr_docs()
        except Exception:  # noqa: BLE001 - a module without source has no comment docs
            continue
        if ("", name) in docs:
            return cand
    return module


def _entry(module: str, name: str, obj: object) -> Iterator[str]:
    target = f"{module}.{name}"
    if inspect.isclass(obj):
        if issubclass(obj, BaseException):
            yield f".. autoexception:: {target}"
        else:
            yield f".. autoclass:: {target}"
            yield "   :members:"
    elif inspect.isfunction(obj) or callable(obj):
        yield f".. autofunction:: {target}"
    yield ""


def module_page(module: str, owner: dict[int, str]) -> str:
    """The reST of one module's page."""
    m = importlib.import_module(module)
    names = exports(module)
    lines = [module, "=" * len(module), "", f".. automodule:: {module}", "   :no-members:", ""]
    data = [n for n in names if not _documentable(getattr(m, n))]
    objs = [n for n in names if _documentable(getattr(m, n))]
    if objs:
        # no current module in the table, so its full names are taken as they are
        lines += [".. py:currentmodule:: None", "", ".. autosummary::", "   :nosignatures:", ""]
        for name in objs:
            lines.append(f"   ~{owner[id(getattr(m, name))]}.{name}")
        lines.append("")
    if data:
        lines += ["Constants", "---------", ""]
    for name in data:
        home = data_owner(module, name)
        if home == module:
            lines += [f".. autodata:: {module}.{name}", "   :no-value:", ""]
        else:
            lines += [f"* ``{name}``: see :data:`{home}.{name}`", ""]
    own = [n for n in objs if owner[id(getattr(m, n))] == module]
    if own:
        lines += ["Reference", "---------", ""]
        for name in own:
            lines += list(_entry(module, name, getattr(m, name)))
    return "\n".join(lines) + "\n"


def index_page(modules: list[str]) -> str:
    """The API index: one toctree over every module page, grouped by top-level part."""
    lines = ["API reference", "=============", "",
             "Every name of every ``__all__`` of the package, from its docstring (generated by",
             "``docs/_ext/apigen.py`` at each build). Start with :mod:`hybrid_pin` (the facade:",
             ":func:`hybrid_pin.load`, :class:`hybrid_pin.HybridRobot`) and",
             ":class:`hybrid_pin.reduction.ReducedDynamics` (the dynamics).", "",
             ".. toctree::", "   :maxdepth: 1", ""]
    lines += [f"   {m}" for m in modules]
    return "\n".join(lines) + "\n"


def write_pages(out: Path) -> list[Path]:
    """Write ``out/index.rst`` and one page per public module; remove pages of gone modules."""
    out.mkdir(parents=True, exist_ok=True)
    modules = public_modules()
    owner = owners()
    written = [out / "index.rst"]
    _write(written[0], index_page(modules))
    for mod in modules:
        path = out / f"{mod}.rst"
        _write(path, module_page(mod, owner))
        written.append(path)
    for stale in set(out.glob("*.rst")) - set(written):
        stale.unlink()
    return written


def _write(path: Path, text: str) -> None:
    # rewrite only on change, so Sphinx's incremental build stays incremental
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")
