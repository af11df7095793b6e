"""Read an arm description file (YAML, safe and bounded loading) into a validated
:class:`ArmSpec`.

The file is untrusted: it is read bounded (:data:`~hybrid_pin.spec.limits.MAX_FILE_BYTES`,
also from ``/dev/zero`` or a pipe), decoded as UTF-8, and parsed by a safe YAML loader that
counts the nodes of the document with every alias expanded and stops past
:data:`~hybrid_pin.spec.limits.MAX_YAML_NODES` (an alias bomb never expands), past
:data:`~hybrid_pin.spec.limits.MAX_YAML_DEPTH` levels of nesting, at a recursive alias and at a
number longer than :data:`~hybrid_pin.spec.limits.MAX_NUMBER_CHARS`, and refuses a key written
twice in one mapping (PyYAML would keep the last one silently: a second ``mass``). See
:mod:`hybrid_pin.spec.limits` for every limit. The parsed mapping is validated by
:func:`hybrid_pin.spec.parse.spec_from_dict`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from hybrid_pin._reading import read_bounded, strip_bom
from hybrid_pin.exceptions import InputLimitError, SpecError
from hybrid_pin.spec.limits import MAX_FILE_BYTES, MAX_NUMBER_CHARS, MAX_YAML_DEPTH, MAX_YAML_NODES
from hybrid_pin.spec.parse import spec_from_dict
from hybrid_pin.spec.types import ArmSpec

__all__ = ["XACRO_HINT", "load_spec", "load_yaml_bounded", "read_yaml_file"]


class _YamlLimit(Exception):
    """A YAML document beyond a limit of :mod:`hybrid_pin.spec.limits` (raised while parsing,
    turned into :class:`InputLimitError` by :func:`load_spec`)."""

    def __init__(self, mark: Any, value: Any, limit: Any, unit: str) -> None:
        super().__init__(unit)
        self.mark = mark
        self.value = value
        self.limit = limit
        self.unit = unit


class _YamlDuplicateKey(Exception):
    """A key written twice in one YAML mapping (PyYAML keeps the last silently; raised while
    parsing, turned into :class:`SpecError` by :func:`load_yaml_bounded`)."""

    def __init__(self, mark: Any, key: str, first_line: int) -> None:
        super().__init__(key)
        self.mark = mark
        self.key = key
        self.first_line = first_line


class _BoundedSafeLoader(yaml.SafeLoader):
    """PyYAML's safe loader that bounds the document it composes.

    Each composed node records its expanded size (1 + the sizes of its children, an alias
    counting the full size of the node it names), computed once per node, so the check costs
    O(file size) whatever the aliases would expand to. Composition stops past
    MAX_YAML_NODES, past MAX_YAML_DEPTH levels and at an alias of a collection that is still
    open (a recursive structure).
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._expanded: dict[yaml.Node, int] = {}
        self._depth = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        """Compose one node as PyYAML does, then record and bound its expanded size.

        Raises:
            _YamlLimit: past MAX_YAML_DEPTH, past MAX_YAML_NODES, or at a recursive alias.
        """
        is_alias = self.check_event(yaml.AliasEvent)
        if self._depth >= MAX_YAML_DEPTH:
            raise _YamlLimit(self.peek_event().start_mark, f"{self._depth + 1} levels",
                             MAX_YAML_DEPTH, "levels of nesting")
        self._depth += 1
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        size = self._expanded.get(node)
        if is_alias:
            if size is None:
                raise _YamlLimit(node.start_mark, "an alias of a collection that contains it",
                                 MAX_YAML_NODES, "nodes (a recursive alias expands forever)")
        else:
            if isinstance(node, yaml.SequenceNode):
                size = 1 + sum(self._expanded[child] for child in node.value)
            elif isinstance(node, yaml.MappingNode):
                size = 1 + sum(self._expanded[k] + self._expanded[v] for k, v in node.value)
                _refuse_duplicate_keys(node)
            else:
                size = 1
            self._expanded[node] = size
        if size > MAX_YAML_NODES:
            raise _YamlLimit(node.start_mark, f"{size} nodes or more", MAX_YAML_NODES,
                             "YAML nodes (aliases counted once per use)")
        return node


def _refuse_duplicate_keys(node: yaml.MappingNode) -> None:
    """Raise _YamlDuplicateKey at the second of two equal scalar keys of a mapping (a merge
    ``<<`` is YAML's own override, and a key merged in may be written again)."""
    seen: dict[tuple[str, str], int] = {}
    for key, _ in node.value:
        if not isinstance(key, yaml.ScalarNode) or key.tag == "tag:yaml.org,2002:merge":
            continue
        if (key.tag, key.value) in seen:
            raise _YamlDuplicateKey(key.start_mark, key.value, seen[(key.tag, key.value)])
        seen[(key.tag, key.value)] = key.start_mark.line + 1


def _bounded_number(constructor: Any) -> Any:
    """Wrap a scalar constructor so that a number's text is bounded before it is parsed
    (Python's int() is quadratic in the digits and refuses more than 4300)."""

    def construct(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> Any:
        if isinstance(node.value, str) and len(node.value) > MAX_NUMBER_CHARS:
            raise _YamlLimit(node.start_mark, node.value, MAX_NUMBER_CHARS,
                             "characters of a number")
        return constructor(loader, node)

    return construct


_BoundedSafeLoader.add_constructor(
    "tag:yaml.org,2002:int", _bounded_number(yaml.SafeLoader.construct_yaml_int))
_BoundedSafeLoader.add_constructor(
    "tag:yaml.org,2002:float", _bounded_number(yaml.SafeLoader.construct_yaml_float))


def _read_bounded(path: Path) -> bytes:
    """The bytes of ``path``, at most MAX_FILE_BYTES, through the one bounded reader
    (:func:`hybrid_pin._reading.read_bounded`: a pipe, a device or a directory is refused
    without blocking; a larger or endless file after MAX_FILE_BYTES + 1 bytes at most)."""
    return read_bounded(path, limit=MAX_FILE_BYTES, field="file", what="YAML file")


def _decode(raw: bytes, source: str) -> str:
    """``raw`` decoded as UTF-8 with universal newlines (as ``Path.read_text`` does)."""
    raw = strip_bom(raw)  # a byte-order mark (Windows editors write one)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise SpecError(f"line {line}", raw[exc.start:exc.start + 8],
                        f"UTF-8 text (byte {exc.start} is not UTF-8)", source) from None
    return text.replace("\r\n", "\n").replace("\r", "\n")


def load_yaml_bounded(text: str, source: str) -> Any:
    """Parse ``text`` with the bounded safe loader.

    Args:
        text: the YAML document.
        source: the file it came from, quoted in errors.

    Raises:
        InputLimitError: beyond a limit (nodes with aliases expanded, nesting, number length),
            naming the line.
        SpecError: not valid YAML (or a scalar that its tag cannot hold), or a key written
            twice in one mapping, naming the line.
    """
    try:
        return yaml.load(text, Loader=_BoundedSafeLoader)  # a SafeLoader subclass: no code
    except _YamlLimit as exc:
        where = f"line {exc.mark.line + 1}" if exc.mark is not None else "file"
        raise InputLimitError(where, exc.value, exc.limit, exc.unit, source) from None
    except _YamlDuplicateKey as exc:
        raise SpecError(f"line {exc.mark.line + 1}", exc.key,
                        f"each key once in a mapping ({exc.key!r} is also on line "
                        f"{exc.first_line}; YAML would keep only the last one)", source) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "file"
        raise SpecError(where, str(exc).splitlines()[0], "valid YAML", source) from exc
    except (ValueError, OverflowError) as exc:  # e.g. a timestamp with month 13
        raise SpecError("file", str(exc), "valid YAML", source) from exc


#: what to do with a xacro file: every reader takes the URDF it expands to
XACRO_HINT = "; a xacro file once expanded (`xacro FILE.urdf.xacro -o FILE.urdf`)"


def load_spec(path: str | Path) -> ArmSpec:
    """Read and validate an arm description from a YAML file.

    The file is read bounded and parsed with limits (see :mod:`hybrid_pin.spec.limits`).

    Args:
        path: the ``.yaml`` file.

    Raises:
        InputLimitError: the file, the YAML document or a field is beyond a limit.
        SpecError: (or a subclass) naming the first bad field; for an XML file (a URDF or
            xacro file), saying which commands take it.
    """
    path = Path(path)
    try:
        return spec_from_dict(read_yaml_file(path), source=str(path))
    except SpecError as exc:
        xml = False
        try:
            if path.is_file():  # a regular file only: opening a FIFO would block
                with path.open("rb") as fh:
                    xml = fh.read(64).lstrip(b"\xef\xbb\xbf \t\r\n")[:1] == b"<"
        except OSError:
            pass  # the first error stands
        if not xml:
            raise
        raise SpecError("file", path.name, "a YAML arm description, not XML; a URDF is loaded "
                        "as it is by hybrid_pin.load and the commands that take ROBOT (check, "
                        "view, export-mjcf, statics, ...)" + XACRO_HINT * (path.suffix == ".xacro"),
                        str(path)) from exc


def read_yaml_file(path: str | Path) -> Any:
    """Read a YAML file bounded (size, UTF-8) and parse it with the bounded safe loader
    (:func:`load_yaml_bounded`): the raw document, not validated (a study file, say).

    Raises:
        InputLimitError, SpecError: as :func:`load_spec` for the file and its YAML.
    """
    path = Path(path)
    source = str(path)
    return load_yaml_bounded(_decode(_read_bounded(path), source), source)


