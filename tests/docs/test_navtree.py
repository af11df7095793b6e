"""Tests of docs/_ext/navtree.py: furo's navigation tree of a page, made from the build's one
neutral tree, equals furo's own soup pass on the toctree Sphinx resolves for that page.

The build itself checks the same on ~12 pages of the real site (tests/docs/test_site.py builds
it); here a small tree in Sphinx's markup covers the cases without a build.
"""

from __future__ import annotations

import sys

import pytest
from _arms import ROOT

pytest.importorskip("sphinx", reason="the [docs] extra is not installed")
navigation = pytest.importorskip("furo.navigation", reason="the [docs] extra is not installed")
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import navtree  # noqa: E402
from sphinx.errors import ExtensionError  # noqa: E402

#: Sphinx's toctree HTML (as render_partial writes it) of a two-level site, for a page at the
#: root that is in no toctree: links are the targets' URIs, nothing is current
NEUTRAL = (
    '<p class="caption" role="heading"><span class="caption-text">Guide</span></p>\n<ul>\n'
    '<li class="toctree-l1"><a class="reference internal" href="intro.html">Intro</a></li>\n'
    '<li class="toctree-l1"><a class="reference internal" href="api/index.html">API</a><ul>\n'
    '<li class="toctree-l2"><a class="reference internal" href="api/a.html">a</a></li>\n'
    '<li class="toctree-l2"><a class="reference internal" href="api/b.html">b</a></li>\n'
    '</ul>\n</li>\n'
    '<li class="toctree-l1"><a class="reference external" href="https://x.org/y.html">X</a>'
    '</li>\n</ul>\n')

#: the same toctree as Sphinx resolves it for each page (``_toctree_add_classes``: the branch
#: of the link to the page is ``current``, links are relative to the page, the page's is #)
RESOLVED = {
    "intro.html": NEUTRAL.replace("<ul>\n<li class=\"toctree-l1\"><a class=\"reference "
                                  "internal\" href=\"intro.html\"",
                                  "<ul class=\"current\">\n<li class=\"toctree-l1 current\">"
                                  "<a class=\"current reference internal\" href=\"#\""),
    "api/b.html": (
        '<p class="caption" role="heading"><span class="caption-text">Guide</span></p>\n'
        '<ul class="current">\n'
        '<li class="toctree-l1"><a class="reference internal" href="../intro.html">Intro</a>'
        '</li>\n<li class="toctree-l1 current"><a class="reference internal" '
        'href="index.html">API</a><ul class="current">\n'
        '<li class="toctree-l2"><a class="reference internal" href="a.html">a</a></li>\n'
        '<li class="toctree-l2 current"><a class="current reference internal" href="#">b</a>'
        '</li>\n</ul>\n</li>\n'
        '<li class="toctree-l1"><a class="reference external" href="https://x.org/y.html">X'
        '</a></li>\n</ul>\n'),
    "api/index.html": (
        '<p class="caption" role="heading"><span class="caption-text">Guide</span></p>\n'
        '<ul class="current">\n'
        '<li class="toctree-l1"><a class="reference internal" href="../intro.html">Intro</a>'
        '</li>\n<li class="toctree-l1 current"><a class="current reference internal" '
        'href="#">API</a><ul>\n'
        '<li class="toctree-l2"><a class="reference internal" href="a.html">a</a></li>\n'
        '<li class="toctree-l2"><a class="reference internal" href="b.html">b</a></li>\n'
        '</ul>\n</li>\n'
        '<li class="toctree-l1"><a class="reference external" href="https://x.org/y.html">X'
        '</a></li>\n</ul>\n'),
    "genindex.html": NEUTRAL,
}


@pytest.mark.parametrize("page", sorted(RESOLVED))
def test_localised_tree_is_furos_own(page):
    tree = navtree.parse(navigation.get_navigation_tree(NEUTRAL))
    html, depth = navtree.localise(tree, page)
    assert html == navigation.get_navigation_tree(RESOLVED[page])
    assert depth == RESOLVED[page].count('toctree-l1 current') + RESOLVED[page].count(
        'toctree-l2 current')


@pytest.mark.hostile
@pytest.mark.parametrize(("html", "match"), [
    ('<ul class="odd"><li class="toctree-l1"></li></ul>', "expected no attributes"),
    ('<ul><li class="mine"><a class="reference internal" href="a.html">a</a></li></ul>',
     "expected toctree-lN classes"),
    ('<ul><li class="toctree-l1"><a href="a.html" class="reference internal">a</a></li></ul>',
     "expected class, then href"),
    ("<ul><li></ul>", "unbalanced"),
    ("<ul><li>", "unclosed"),
])
def test_a_tree_it_cannot_mark_is_refused(html, match):
    """A tree of another shape (a furo or Sphinx version that writes other markup) fails the
    build instead of giving pages a wrong sidebar."""
    with pytest.raises(ExtensionError, match=match):
        navtree.localise(navtree.parse(html), "a.html")
