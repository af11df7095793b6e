"""The package's import layers (issue 12, rule 1), read from the source with :mod:`ast`.

Rules, each reported as ``file:line: the import — the rule — the two layers``:

(a) dependencies point down: a module imports only modules of its own or a lower layer of
    :data:`LAYERS` (imports under ``if TYPE_CHECKING:`` are exempt: they never run);
    inside one layer the imports form no cycle;
(b) a module imports hybrid_pin only at its top, never inside a function (except in ``cli``,
    which loads a command's module lazily);
(c) no private name (``_x``) of one module is imported or reached as an attribute by another
    (a public name of a private module, ``from hybrid_pin._validate import vector_text``,
    is fine);
(d) every module is at most :data:`MAX_MODULE_LINES` lines, save the ones in
    :data:`SIZE_ALLOWLIST` (which names why, and is emptied as modules are split);
(e) every module of the package is in :data:`LAYERS`;
(f) the tests import no private name of the package.

:func:`check_package` and :func:`check_tests` are plain functions over a directory: the
self-tests run them on small fake packages written into ``tmp_path`` (a planted upward
import must be reported), the other tests on the real tree.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import pytest
from _arms import ROOT

PACKAGE = "hybrid_pin"

#: module (dotted, relative to ``hybrid_pin``; a package stands for all its modules) -> layer,
#: lowest first. A module may import only modules of its own or a lower layer.
LAYERS: dict[str, int] = {
    "exceptions": 0,
    "tolerances": 1,
    "_validate": 2,
    "_progress": 2,
    "_reading": 2,  # the one bounded reader of every input file
    "_exclusive": 2,  # the one-caller-at-a-time guard of ReducedDynamics and its trackers
    "_files": 2,
    "_tables": 2,
    "_extras": 2,  # optional imports -> MissingDependencyError
    "dh": 3,
    "spec": 4,
    "description": 5,
    "topology": 6,
    "mode_point": 6,  # the assembly-mode point of a loop solving a pivot and a slide
    "model": 7,
    "model_data": 7,  # a model with its data: the robot every numeric function takes
    "model_checks": 7,  # the input checks of the model's build (model imports them)
    "actuators": 7,  # force limits of u from the model's records (effort_bounds)
    "hydraulics": 7,  # cylinder pressures/flows from the model's records and τ_u, u̇
    "closures": 8,
    "closure_derivatives": 9,  # second-order kinematics of the closure rows (compiled algebra)
    "kernels": 9,
    "assembly": 10,
    "kinematics": 11,
    "frames": 11,  # a frame as a function of u through the loops, its derivatives
    "reduction": 12,
    # the RK4 integrator of Eq. 17: ReducedDynamics.simulate (reduction) runs it on the
    # reduction's per-state terms, so both share a layer (one way: simulation -> reduction.terms)
    "simulation": 12,
    "branch_hint": 13,  # a loop's sign from a drawn pose: assembles on a model, used by robot
    "robot": 14,
    # reports on the facade: statics/joint reactions over poses, workspace maps
    "statics": 15,
    "workspace": 15,
    "reports": 15,
    "load_chart": 15,  # rated capacity over outreach x height, on the facade's IK and statics
    "poses": 15,  # designer poses: joint values with units, tool targets -> u (on the facade)
    "symbolic": 15,
    "visualization": 16,
    "study": 16,  # design studies: candidates built from a description, evaluated on statics/workspace
    "mjcf_maps": 16,  # Pinocchio q, v -> MuJoCo qpos, dof addresses of an exported model
    "mjcf": 16,  # MJCF export of a robot (like the visualization, an output of the facade)
    "ocp": 16,  # optimal control on crocoddyl in minimal coordinates (replays on mjcf, poses)
    "paper": 17,
    "examples": 18,
    "benchmarks": 19,
    "cli": 20,
    "__init__": 21,  # the top-level hybrid_pin/__init__.py (a sub-package's is its package's)
    "__main__": 21,
}

#: modules that may import hybrid_pin inside a function (lazy loading of a command's module)
LAZY_IMPORTS_ALLOWED = ("cli",)

MAX_MODULE_LINES = 400

#: path (relative to the repository) -> why it is still longer than MAX_MODULE_LINES.
#: Issue 12 splits each of these by concept; remove the entry in the commit that does it
#: (an entry for a file that is short enough or gone fails the test).
SIZE_ALLOWLIST: dict[str, str] = {}


@dataclass(frozen=True)
class Violation:
    """One broken rule at one place."""

    rule: str
    module: str  # dotted name of the offending module (or the test file's name)
    where: str  # "path:line"
    message: str

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts.pop()
    return ".".join(parts)


def _layer_key(module: str, package: str, layers: Mapping[str, int]) -> str | None:
    """The key of :data:`LAYERS` that holds ``module`` (the longest matching prefix)."""
    if module == package:
        return "__init__"
    parts = module.split(".")[1:]
    for n in range(len(parts), 0, -1):
        key = ".".join(parts[:n])
        if key in layers:
            return key
    return None


def _describe(key: str | None, layers: Mapping[str, int]) -> str:
    return "no layer" if key is None else f"layer {layers[key]} '{key}'"


@dataclass(frozen=True)
class _Import:
    node: ast.Import | ast.ImportFrom
    target: str  # the hybrid_pin module it loads
    name: str | None  # the imported name when it is not a module (from m import name)
    local: bool  # inside a function
    typing_only: bool  # under `if TYPE_CHECKING:`


class _Package:
    """The modules of a package directory and a resolver for its imports."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.name = root.name
        self.files = {_module_name(p, root): p for p in sorted(root.rglob("*.py"))}

    def is_module(self, dotted: str) -> bool:
        if dotted in self.files:
            return True
        rel = Path(*dotted.split(".")[1:]) if "." in dotted else Path()
        return dotted.split(".")[0] == self.name and (self.root / rel).is_dir()

    def absolute(self, node: ast.ImportFrom, module: str, path: Path) -> str | None:
        if node.level == 0:
            return node.module
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        parts = package.split(".")
        if node.level - 1 >= len(parts):
            return None
        base = ".".join(parts[: len(parts) - (node.level - 1)])
        return f"{base}.{node.module}" if node.module else base

    def imports(self, tree: ast.Module, module: str, path: Path) -> Iterator[_Import]:
        """Every import of this package in ``tree``, one per imported module or name."""

        def visit(node: ast.AST, local: bool, typing_only: bool) -> Iterator[_Import]:
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] == self.name:
                        yield _Import(node, alias.name, None, local, typing_only)
            elif isinstance(node, ast.ImportFrom):
                base = self.absolute(node, module, path)
                if base is not None and base.split(".")[0] == self.name:
                    for alias in node.names:
                        sub = f"{base}.{alias.name}"
                        if alias.name != "*" and self.is_module(sub):
                            yield _Import(node, sub, None, local, typing_only)
                        else:
                            yield _Import(node, base, alias.name, local, typing_only)
            for child in ast.iter_child_nodes(node):
                if isinstance(node, ast.If) and _is_type_checking(node.test):
                    child_typing = typing_only or child in node.body
                else:
                    child_typing = typing_only
                child_local = local or isinstance(
                    node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
                yield from visit(child, child_local, child_typing)

        yield from visit(tree, False, False)

    def module_aliases(self, tree: ast.Module, module: str, path: Path) -> dict[str, str]:
        """Names bound to a module of this package (``import hybrid_pin.x as y``,
        ``from hybrid_pin import x``) -> the module's dotted name."""
        aliases: dict[str, str] = {}
        for imp in self.imports(tree, module, path):
            if imp.name is not None:
                continue
            if isinstance(imp.node, ast.Import):
                for alias in imp.node.names:
                    if alias.name == imp.target:
                        if alias.asname:
                            aliases[alias.asname] = imp.target
                        else:
                            aliases[imp.target.split(".")[0]] = self.name
            else:
                for alias in imp.node.names:
                    if imp.target.endswith(f".{alias.name}"):
                        aliases[alias.asname or alias.name] = imp.target
        return aliases


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _private_names(pkg: _Package, tree: ast.Module, module: str, path: Path,
                   where_prefix: str, rule: str, who: str) -> Iterator[Violation]:
    """Private names imported from, or reached as attributes of, another module of ``pkg``."""
    for imp in pkg.imports(tree, module, path):
        if imp.name is not None and _is_private(imp.name) and imp.target != module:
            yield Violation(
                rule, module, f"{where_prefix}:{imp.node.lineno}",
                f"`from {imp.target} import {imp.name}` — rule ({rule}) {who} imports the "
                f"private name {imp.name!r} of {imp.target}: make it public (in a `_module.py` "
                "if it is nobody's API) or move it to where it is used")
    aliases = pkg.module_aliases(tree, module, path)
    for node in ast.walk(tree):
        if not isinstance(node, ast.Attribute):
            continue
        chain: list[str] = []
        base: ast.expr = node
        while isinstance(base, ast.Attribute):
            chain.append(base.attr)
            base = base.value
        if not isinstance(base, ast.Name) or base.id not in aliases:
            continue
        target = aliases[base.id]
        attrs = list(reversed(chain))
        while attrs and pkg.is_module(f"{target}.{attrs[0]}"):
            target = f"{target}.{attrs.pop(0)}"
        if len(attrs) == 1 and _is_private(attrs[0]) and target != module:
            yield Violation(
                rule, module, f"{where_prefix}:{node.lineno}",
                f"`{ast.unparse(node)}` — rule ({rule}) {who} uses the private name "
                f"{attrs[0]!r} of {target}")


def check_package(root: Path, layers: Mapping[str, int] = LAYERS,
                  lazy_allowed: tuple[str, ...] = LAZY_IMPORTS_ALLOWED) -> list[Violation]:
    """Rules (a), (b), (c) and (e) on the package at ``root`` (a directory with
    ``__init__.py``); paths in the messages are relative to ``root.parent``."""
    pkg = _Package(root)
    out: list[Violation] = []
    edges: dict[str, dict[str, str]] = {}  # same-layer module -> module -> where
    for module, path in pkg.files.items():
        rel = path.relative_to(root.parent).as_posix()
        key = _layer_key(module, pkg.name, layers)
        if key is None:
            out.append(Violation(
                "e", module, f"{rel}:1",
                f"module {module} is not in the layer map — rule (e): add it to LAYERS in "
                "tests/test_layers.py (the layer of the concept it implements)"))
            continue
        tree = ast.parse(path.read_text(), filename=rel)
        seen: set[tuple[int, str]] = set()  # (statement, module): once for all its names
        for imp in pkg.imports(tree, module, path):
            if (id(imp.node), imp.target) in seen:
                continue
            seen.add((id(imp.node), imp.target))
            where = f"{rel}:{imp.node.lineno}"
            text = ast.unparse(imp.node)
            target_key = _layer_key(imp.target, pkg.name, layers)
            if imp.local and key not in lazy_allowed:
                out.append(Violation(
                    "b", module, where,
                    f"`{text}` — rule (b) function-local import of {imp.target} in {module} "
                    f"({_describe(key, layers)}): import it at the module's top"))
            if target_key is None or imp.typing_only or imp.target == module:
                continue
            if layers[target_key] > layers[key]:
                out.append(Violation(
                    "a", module, where,
                    f"`{text}` — rule (a) upward import: {module} ({_describe(key, layers)}) "
                    f"imports {imp.target} ({_describe(target_key, layers)})"))
            elif layers[target_key] == layers[key]:
                edges.setdefault(module, {}).setdefault(imp.target, where)
        out.extend(_private_names(pkg, tree, module, path, rel, "c", module))
    out.extend(_cycles(edges, pkg.name, layers))
    return out


def _cycles(edges: dict[str, dict[str, str]], package: str,
            layers: Mapping[str, int]) -> Iterator[Violation]:
    """Rule (a), inside one layer: each strongly connected group of modules (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, {}):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for v in sorted(edges):
        if v not in index:
            connect(v)
    for group in groups:
        members = set(group)
        links = [f"{a} -> {b} ({where})" for a in group for b, where in edges.get(a, {}).items()
                 if b in members]
        key = _layer_key(group[0], package, layers)
        yield Violation(
            "a", group[0], links[0].rsplit("(", 1)[1].rstrip(")"),
            f"import cycle inside {_describe(key, layers)} — rule (a): {', '.join(links)}")


def check_sizes(paths: list[Path], base: Path, max_lines: int = MAX_MODULE_LINES,
                allowlist: Mapping[str, str] = SIZE_ALLOWLIST) -> list[Violation]:
    """Rule (d) on ``paths``; an allowlist entry that is no longer needed is reported too."""
    out = []
    seen = set()
    for path in paths:
        rel = path.relative_to(base).as_posix()
        seen.add(rel)
        n = len(path.read_text().splitlines())
        if n > max_lines and rel not in allowlist:
            out.append(Violation("d", rel, f"{rel}:{n}",
                                 f"{n} lines — rule (d) a module has at most {max_lines} lines: "
                                 "split it by concept"))
        elif n <= max_lines and rel in allowlist:
            out.append(Violation("d", rel, f"{rel}:1",
                                 f"{n} lines, within {max_lines} — rule (d): remove its entry "
                                 "from SIZE_ALLOWLIST"))
    for rel in sorted(set(allowlist) - seen):
        out.append(Violation("d", rel, rel, "no such module — rule (d): remove its entry from "
                                            "SIZE_ALLOWLIST"))
    return out


def check_tests(tests: Path, root: Path) -> list[Violation]:
    """Rule (f): the test files in ``tests`` (and its subfolders) import no private name of the
    package at ``root``."""
    pkg = _Package(root)
    out: list[Violation] = []
    for path in sorted(tests.rglob("*.py")):
        rel = path.relative_to(tests.parent).as_posix()
        tree = ast.parse(path.read_text(), filename=rel)
        out.extend(_private_names(pkg, tree, path.stem, path, rel, "f", f"test {rel}"))
    return out


def _report(violations: list[Violation]) -> str:
    by_module: dict[str, list[Violation]] = {}
    for v in violations:
        by_module.setdefault(v.module, []).append(v)
    lines = [f"{len(violations)} violation(s):"]
    for module in sorted(by_module):
        lines.append(f"{module}:")
        lines.extend(f"  {v}" for v in by_module[module])
    return "\n".join(lines)


def _package_files() -> list[Path]:
    return sorted((ROOT / PACKAGE).rglob("*.py")) + sorted((ROOT / "scripts").glob("*.py"))


# --- self-tests: the checker on small fake packages -------------------------------------------

def _fake_package(tmp_path: Path, files: Mapping[str, str]) -> Path:
    root = tmp_path / PACKAGE
    for name, text in {"__init__.py": "", **files}.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def test_checker_reports_a_planted_upward_import(tmp_path):
    root = _fake_package(tmp_path, {
        "robot.py": "class HybridRobot:\n    pass\n",
        "closures.py": '"""Closures."""\n\nfrom hybrid_pin.robot import HybridRobot\n',
    })
    violations = check_package(root)
    assert [(v.rule, v.where) for v in violations] == [("a", "hybrid_pin/closures.py:3")]
    message = violations[0].message
    assert "upward import" in message and "from hybrid_pin.robot import HybridRobot" in message
    assert "layer 8 'closures'" in message and "layer 14 'robot'" in message


def test_checker_passes_downward_and_typing_only_imports(tmp_path):
    root = _fake_package(tmp_path, {
        "exceptions.py": "class HybridPinError(Exception):\n    pass\n",
        "robot.py": "from hybrid_pin import closures\nfrom hybrid_pin.exceptions import *\n",
        "closures.py": ("from typing import TYPE_CHECKING\n\nfrom . import exceptions\n"
                        "if TYPE_CHECKING:\n    from hybrid_pin.robot import HybridRobot\n"),
        "cli/__init__.py": "def main():\n    from hybrid_pin import robot\n",
    })
    assert check_package(root) == []


def test_checker_reports_function_local_and_relative_upward_imports(tmp_path):
    root = _fake_package(tmp_path, {
        "model.py": "",
        "spec/__init__.py": "",
        "spec/io.py": ("def load():\n    from ..model import HybridModel\n"
                       "    from hybrid_pin.spec import types\n"),
        "spec/types.py": "",
    })
    found = sorted((v.rule, v.where) for v in check_package(root))
    assert found == [("a", "hybrid_pin/spec/io.py:2"), ("b", "hybrid_pin/spec/io.py:2"),
                     ("b", "hybrid_pin/spec/io.py:3")]


def test_checker_reports_private_names_across_modules(tmp_path):
    root = _fake_package(tmp_path, {
        "_validate.py": "def vector_text():\n    pass\n",
        "reduction.py": "def _helper():\n    pass\n",
        "simulation.py": ("from hybrid_pin import _validate, reduction\n"
                          "from hybrid_pin._validate import vector_text\n"
                          "from hybrid_pin.reduction import _helper\n"
                          "x = reduction._helper\n"),
    })
    found = sorted((v.rule, v.where) for v in check_package(root))
    assert found == [("c", "hybrid_pin/simulation.py:3"), ("c", "hybrid_pin/simulation.py:4")]


def test_checker_reports_a_cycle_inside_a_layer(tmp_path):
    root = _fake_package(tmp_path, {
        "_validate.py": "from hybrid_pin._files import write\n",
        "_files.py": "from hybrid_pin import _progress\n",
        "_progress.py": "import hybrid_pin._validate\n",
    })
    violations = check_package(root)
    assert [v.rule for v in violations] == ["a"]
    assert "import cycle inside layer 2" in violations[0].message
    for name in ("_validate", "_files", "_progress"):
        assert f"hybrid_pin.{name} ->" in violations[0].message


def test_checker_reports_a_module_missing_from_the_layer_map(tmp_path):
    root = _fake_package(tmp_path, {"helpers.py": ""})
    violations = check_package(root)
    assert [(v.rule, v.module) for v in violations] == [("e", "hybrid_pin.helpers")]
    assert "add it to LAYERS" in violations[0].message


def test_checker_reports_long_modules_and_stale_allowlist_entries(tmp_path):
    root = _fake_package(tmp_path, {"long.py": "x = 1\n" * 5, "short.py": "", "kept.py": "x\n" * 5})
    allow = {"hybrid_pin/short.py": "was long", "hybrid_pin/gone.py": "was long",
             "hybrid_pin/kept.py": "being split"}
    found = sorted((v.module, v.message.split(" — ")[0])
                   for v in check_sizes(sorted(root.rglob("*.py")), tmp_path, 4, allow))
    assert found == [("hybrid_pin/gone.py", "no such module"), ("hybrid_pin/long.py", "5 lines"),
                     ("hybrid_pin/short.py", "0 lines, within 4")]


def test_checker_reports_private_names_imported_by_tests(tmp_path):
    root = _fake_package(tmp_path, {"reduction.py": "", "_validate.py": ""})
    tests = tmp_path / "tests"
    tests.mkdir()
    (tests / "test_x.py").write_text(
        "from hybrid_pin._validate import vector_text\nfrom hybrid_pin.reduction import _split\n"
        "import hybrid_pin.reduction as red\n\n\ndef test():\n    red._terms()\n")
    (tests / "reduction").mkdir()
    (tests / "reduction" / "test_y.py").write_text("from hybrid_pin.reduction import _split\n")
    found = [(v.rule, v.where) for v in check_tests(tests, root)]
    assert found == [("f", "tests/reduction/test_y.py:1"), ("f", "tests/test_x.py:2"),
                     ("f", "tests/test_x.py:7")]


# --- the real tree -----------------------------------------------------------------------------

def _real(rule: str) -> list[Violation]:
    return [v for v in check_package(ROOT / PACKAGE) if v.rule == rule]


@pytest.mark.parametrize("rule", ["a", "b", "c", "e"],
                         ids=["no-upward-import-or-cycle", "no-function-local-import",
                              "no-private-name-across-modules", "every-module-in-layer-map"])
def test_package_layers(rule):
    violations = _real(rule)
    assert not violations, _report(violations)


def test_module_sizes():
    violations = check_sizes(_package_files(), ROOT)
    assert not violations, _report(violations)


def test_tests_import_no_private_name():
    violations = check_tests(ROOT / "tests", ROOT / PACKAGE)
    assert not violations, _report(violations)
