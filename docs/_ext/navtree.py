"""furo's navigation tree, computed once per build instead of once per page (issue 27).

furo renders the whole site's toctree (``collapse=False, maxdepth=-1``) for every page and
runs it through BeautifulSoup to add its checkboxes: ~45 % of the build's CPU for 200 pages.
The tree only differs between pages in two things, both set by Sphinx's toctree resolution:
the links, relative to the page, and the ``current`` classes on the branch that leads to the
page (with furo's ``checked`` checkbox and ``current-page`` class on it). So:

1. before furo's ``html-page-context`` handler, the page's ``toctree()`` returns, for furo's
   arguments, the tree resolved for a page that is in no toctree at the site's root (links
   are then the targets' URIs, nothing is current): the same string on every page, so
   furo's cached (``lru_cache``) soup pass runs once;
2. after it, :func:`localise` rewrites that HTML for the page, as Sphinx would have resolved
   it: the links made relative to the page (``#`` for the page itself) and the branch of each
   link to the page marked ``current``, furo's way.

The result is the same HTML as furo's own (``diff -rq`` of two builds: 0 files). The build
checks it: on the first page of each folder and toctree depth (:data:`CHECKS`, ~10 pages), it
also computes furo's tree the original way and fails on any difference, naming the page.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from sphinx.environment.adapters.toctree import global_toctree_for_doc
from sphinx.errors import ExtensionError
from sphinx.util.osutil import relative_uri

#: furo's toctree() arguments for its navigation tree (furo/__init__.py)
FURO_KWARGS = {"collapse": False, "titles_only": True, "maxdepth": -1, "includehidden": True}
#: the page the neutral tree is resolved for: at the root, and in no toctree
NEUTRAL = "__navtree_neutral__"
_TAG = re.compile(r"<(/?)(li|ul|a|input)\b([^>]*)>")
_CLASS = re.compile(r' class="([^"]*)"')
_INTERNAL = re.compile(r' class="reference internal" href="[^"]*"')


@dataclass
class _Node:
    """A ``<li>``, ``<ul>`` or ``<a>`` of the neutral tree: where its tag is, its parent."""

    tag: str
    start: int  # the tag's span in the neutral HTML
    end: int
    attrs: str
    parent: _Node | None
    checkbox: tuple[int, int] | None = None  # an <li>'s furo checkbox (<input>) span
    href: tuple[int, int] | None = None  # an <a>'s href value span
    children: list[_Node] = field(default_factory=list)


@dataclass
class _Tree:
    """The neutral navigation HTML and its parsed elements, in document order."""

    html: str
    nodes: list[_Node]
    links: list[_Node]  # the internal <a> elements


def parse(html: str) -> _Tree:
    """The ``<li>``/``<ul>``/``<a>`` elements of furo's navigation HTML (no current page).

    Raises:
        ExtensionError: a tag this module does not know how to mark (then the tree would not
            be furo's).
    """
    nodes: list[_Node] = []
    links: list[_Node] = []
    stack: list[_Node] = []
    for m in _TAG.finditer(html):
        closing, tag, attrs = m.group(1), m.group(2), m.group(3)
        if closing:
            if tag in ("li", "ul"):
                if not stack or stack[-1].tag != tag:
                    raise ExtensionError(f"navtree: unbalanced </{tag}> at {m.start()}")
                stack.pop()
            continue
        parent = stack[-1] if stack else None
        if tag == "input":
            if parent is None or parent.tag != "li" or "toctree-checkbox" not in attrs:
                raise ExtensionError(f"navtree: unexpected <input> at {m.start()}")
            parent.checkbox = (m.start(), m.end())
            continue
        node = _Node(tag, m.start(), m.end(), attrs, parent)
        nodes.append(node)
        if parent is not None:
            parent.children.append(node)
        if tag == "a":
            classes = _CLASS.search(attrs)
            if classes and classes.group(1) == "reference internal":
                if not _INTERNAL.fullmatch(attrs):
                    raise ExtensionError(f"navtree: <a{attrs}> (expected class, then href)")
                base = m.start() + len("<a") + len(' class="reference internal" href="')
                node.href = (base, base + len(attrs) - len(' class="reference internal" '
                                                            'href=""'))
                links.append(node)
        else:
            if tag == "ul" and attrs:
                raise ExtensionError(f"navtree: <ul{attrs}> (expected no attributes)")
            stack.append(node)
    if stack:
        raise ExtensionError("navtree: unclosed <li>/<ul> in the navigation tree")
    return _Tree(html, nodes, links)


def localise(tree: _Tree, page_uri: str) -> tuple[str, int]:
    """The navigation HTML of the page whose URI is ``page_uri``: what Sphinx's toctree
    resolution and furo's soup pass give for that page.

    Sphinx (``_toctree_add_classes``) appends ``current`` to every element on the branch of a
    link to the page without an anchor (once per such link) and makes each link relative;
    furo then checks the checkbox of every ``current`` ``<li>`` and adds ``current-page`` to the
    last one.

    Returns:
        The HTML, and the number of ``<li>`` marked ``current`` (the page's depth in the tree).
    """
    html = tree.html
    count: dict[int, int] = {}
    for a in tree.links:
        uri = html[a.href[0]:a.href[1]]
        if uri == page_uri:  # a link to the page itself, no anchor: its branch is current
            node: _Node | None = a
            while node is not None:
                count[id(node)] = count.get(id(node), 0) + 1
                node = node.parent
    current_li = [n for n in tree.nodes if n.tag == "li" and id(n) in count]
    last = current_li[-1] if current_li else None
    edits: list[tuple[int, int, str]] = []
    for a in tree.links:
        uri = html[a.href[0]:a.href[1]]
        target, sep, anchor = uri.partition("#")
        rel = relative_uri(page_uri, target) + sep + anchor if target else uri
        k = count.get(id(a), 0)
        if k:
            edits.append((a.start, a.href[1],
                          f'<a class="{"current " * k}reference internal" href="{rel or "#"}'))
        elif rel != uri:
            edits.append((a.href[0], a.href[1], rel or "#"))
    for n in tree.nodes:
        k = count.get(id(n), 0)
        if not k or n.tag == "a":
            continue
        if n.tag == "ul":
            edits.append((n.start, n.end, f'<ul class="{" ".join(["current"] * k)}">'))
            continue
        classes = _CLASS.search(n.attrs)
        words = classes.group(1).split() if classes else []
        if not words or not words[0].startswith("toctree-l") or set(words[1:]) - {
                "has-children"}:
            raise ExtensionError(f"navtree: <li{n.attrs}> (expected toctree-lN classes)")
        words[1:1] = ["current"] * k
        if n is last:
            words.append("current-page")
        attrs = n.attrs[:classes.start(1)] + " ".join(words) + n.attrs[classes.end(1):]
        edits.append((n.start, n.end, f"<li{attrs}>"))
        if n.checkbox is not None:
            box = html[n.checkbox[0]:n.checkbox[1]]
            at = box.index(' class="toctree-checkbox"')
            edits.append((n.checkbox[0], n.checkbox[1], box[:at] + ' checked=""' + box[at:]))
    edits.sort()
    out, pos = [], 0
    for start, end, text in edits:
        out += [html[pos:start], text]
        pos = end
    out.append(html[pos:])
    return "".join(out), len(current_li)


def _before_furo(app: Any, pagename: str, templatename: str, context: dict,
                 doctree: Any) -> None:
    """Give furo the neutral tree (:data:`NEUTRAL`) for its ``toctree()`` call."""
    original = context.get("toctree")
    if original is None:
        return
    builder = app.builder
    if not hasattr(builder, "_navtree_neutral"):
        if NEUTRAL in builder.env.all_docs:
            raise ExtensionError(f"navtree: a document is named {NEUTRAL!r}")
        node = global_toctree_for_doc(builder.env, NEUTRAL, builder, tags=builder.tags,
                                      **FURO_KWARGS)
        builder._navtree_neutral = builder.render_partial(node)["fragment"] if node else ""
        builder._navtree_checked = set()
    neutral = builder._navtree_neutral

    def toctree(**kwargs: Any) -> str:
        return neutral if kwargs == FURO_KWARGS else original(**kwargs)

    context["toctree"] = toctree
    context["_navtree_original"] = original


#: a page is checked against furo's own tree when it is the first of its (folder, depth of
#: its link in the tree) pair: every kind of branch the site has, ~10 pages per build
CHECKS = "first page of each (folder, depth)"


def _after_furo(app: Any, pagename: str, templatename: str, context: dict,
                doctree: Any) -> None:
    """Replace furo's (neutral) tree by the page's own, and check it on :data:`CHECKS`."""
    original = context.pop("_navtree_original", None)
    neutral = context.get("furo_navigation_tree")
    if original is None or not neutral:
        return
    builder = app.builder
    tree = getattr(builder, "_navtree_tree", None)
    if tree is None or tree.html != neutral:
        tree = builder._navtree_tree = parse(neutral)
    page_uri = builder.get_target_uri(pagename)
    html, depth = localise(tree, page_uri)
    context["furo_navigation_tree"] = html
    key = (pagename.rpartition("/")[0], depth)
    if key not in builder._navtree_checked:
        builder._navtree_checked.add(key)
        from furo.navigation import get_navigation_tree

        expected = get_navigation_tree(original(**FURO_KWARGS))
        if html != expected:
            raise ExtensionError(f"navtree: the navigation tree of {pagename!r} differs from "
                                 "furo's own; remove 'navtree' from docs/conf.py's extensions")


def setup(app: Any) -> dict[str, Any]:
    """Register the two ``html-page-context`` handlers around furo's (priority 500)."""
    app.connect("html-page-context", _before_furo, priority=400)
    app.connect("html-page-context", _after_furo, priority=600)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
