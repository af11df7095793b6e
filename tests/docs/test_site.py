"""The documentation site (issue 27): it builds with -W -n, every public name is in the
reference, every internal link resolves, and Chromium renders its pages.

The site is built once per module (``site`` fixture): ``python -m sphinx -W --keep-going -n``
into a temporary folder, the gallery and the cookbook executed (sphinx-gallery aborts the build
when an example raises, so a cookbook recipe whose assertion fails fails here). The other
tests read the built HTML.
"""

from __future__ import annotations

import importlib
import inspect
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
from _arms import ROOT

pytest.importorskip("sphinx", reason="the [docs] extra is not installed")
pytest.importorskip("sphinx_gallery", reason="the [docs] extra is not installed")

DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))
import apigen  # noqa: E402

#: the gallery must show at least this many executed examples (issue 27)
MIN_GALLERY = 8
#: the cookbook's answers (issue 27: five questions)
COOKBOOK = 5
#: a page that Chromium cannot render within this is broken [s]
CHROMIUM_TIMEOUT = 120
CHROMIUM = shutil.which("chromium")


#: what a build writes into its source folder (gitignored in a checkout)
BUILD_OUTPUTS = ("_build", "api", "auto_examples", "auto_cookbook", "sg_execution_times.rst")


def source_mirror(folder: Path) -> Path:
    """``folder`` holding a copy of docs/ beside links to the rest of the checkout: the build
    writes its generated pages (the API reference, the executed gallery) into its source
    folder, and a build in the checkout would change files that other tests (the fuzz tests'
    "nothing outside the temporary folder changed") and the user own."""
    shutil.copytree(DOCS, folder / "docs", ignore=shutil.ignore_patterns(*BUILD_OUTPUTS))
    for entry in ROOT.iterdir():
        if entry.name != "docs" and not entry.name.startswith("."):
            (folder / entry.name).symlink_to(entry)
    return folder


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """Build the site once, from a mirror of the checkout (:func:`source_mirror`); returns the
    HTML folder."""
    out = tmp_path_factory.mktemp("site")
    src = source_mirror(tmp_path_factory.mktemp("site_source"))
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-n", "-q", "-b", "html",
         "-d", str(out / "doctrees"), str(src / "docs"), str(out / "html")],
        capture_output=True, text=True, env=env, cwd=src)
    assert proc.returncode == 0, f"the docs build failed:\n{proc.stderr[-6000:]}"
    return out / "html"


class _Page(HTMLParser):
    """Ids, links and images of one HTML page."""

    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()
        self.links: list[str] = []
        self.images: list[str] = []

    def handle_starttag(self, tag, attrs):  # noqa: ANN001
        attrs = dict(attrs)
        if attrs.get("id"):
            self.ids.add(attrs["id"])
        if tag == "a" and attrs.get("href"):
            self.links.append(attrs["href"])
        if tag in ("img", "script", "link") and (attrs.get("src") or attrs.get("href")):
            (self.images if tag == "img" else self.links).append(attrs.get("src") or attrs["href"])


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def _docstring(module: str, name: str) -> str:
    obj = getattr(importlib.import_module(module), name)
    if apigen._documentable(obj):
        return inspect.getdoc(obj) or ""
    from sphinx.pycode import ModuleAnalyzer

    home = apigen.data_owner(module, name)
    return "\n".join(ModuleAnalyzer.for_module(home).find_attr_docs().get(("", name), []))


def test_every_public_name_has_a_docstring():
    """Every name of every ``__all__`` of a public module has its own docstring (a constant:
    its ``#:`` comment); a class or function must not inherit its only text from object."""
    missing = []
    for module, names in apigen.public_names().items():
        for name in names:
            text = _docstring(module, name).strip()
            obj = getattr(importlib.import_module(module), name)
            inherited = inspect.isclass(obj) and obj.__doc__ is None
            if not text or inherited:
                missing.append(f"{module}.{name}")
    assert not missing, f"{len(missing)} public names without a docstring: {missing}"


def test_every_public_name_is_in_the_reference_with_a_summary(site):
    """Each ``__all__`` name has its entry (an anchor) on its owner's page, and every
    exporting page's summary table links to it with a non-empty summary line."""
    owner = apigen.owners()
    problems = []
    for module, names in apigen.public_names().items():
        page = site / "api" / f"{module}.html"
        if not page.exists():
            problems.append(f"no page for {module}")
            continue
        html = page.read_text(encoding="utf-8")
        for name in names:
            obj = getattr(importlib.import_module(module), name)
            if apigen._documentable(obj):
                full = f"{owner[id(obj)]}.{name}"
                target = site / "api" / f"{owner[id(obj)]}.html"
                if f'id="{full}"' not in target.read_text(encoding="utf-8"):
                    problems.append(f"{full}: no entry")
                row = re.search(rf'href="[^"]*#{re.escape(full)}"[^>]*>.*?</a></p>\s*</td>\s*'
                                rf'<td><p>(.*?)</p>', html, flags=re.S)
                if row is None or not re.sub(r"<[^>]+>", "", row.group(1)).strip():
                    problems.append(f"{module}.{name}: no summary row")
            else:
                home = apigen.data_owner(module, name)
                text = (site / "api" / f"{home}.html").read_text(encoding="utf-8")
                if f'id="{home}.{name}"' not in text:
                    problems.append(f"{home}.{name}: no entry")
    assert not problems, "\n".join(problems[:50])


def test_internal_links_resolve(site):
    """Every relative link, image and script of every page points at a file of the site,
    and a link's #fragment at an id of that page."""
    pages = {p: _parse(p) for p in site.rglob("*.html")}
    broken = []
    for path, page in pages.items():
        for ref in page.links + page.images:
            parts = urlsplit(ref)
            if parts.scheme or ref.startswith(("//", "mailto:")):
                continue
            target = (path.parent / unquote(parts.path)).resolve() if parts.path else path
            if not target.exists():
                broken.append(f"{path.relative_to(site)}: {ref}")
            elif parts.fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else _parse(target).ids
                if unquote(parts.fragment) not in ids:
                    broken.append(f"{path.relative_to(site)}: {ref} (no such anchor)")
    assert not broken, f"{len(broken)} broken links:\n" + "\n".join(broken[:40])


def test_gallery_and_cookbook_ran_with_figures_and_notebooks(site):
    """>= 8 gallery examples and the five recipes were executed (their output is on the
    page), the gallery's with a figure, each downloadable as a notebook."""
    examples = sorted((site / "auto_examples").glob("plot_*.html"))
    recipes = sorted((site / "auto_cookbook").glob("recipe_*.html"))
    assert len(examples) >= MIN_GALLERY and len(recipes) == COOKBOOK
    with_figure = 0
    for page in examples + recipes:
        html = page.read_text(encoding="utf-8")
        assert ".ipynb" in html, f"{page.name}: no notebook download"
        assert "sphx-glr-script-out" in html or "sphx_glr_" in html, f"{page.name}: not executed"
        with_figure += bool(re.search(r'<img[^>]+sphx_glr_\w+_\d+\.png', html))
    assert with_figure >= MIN_GALLERY


def _chromium_dom(html: Path, profile: Path) -> tuple[str, str]:
    proc = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr",
         "--v=1", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
         "--virtual-time-budget=5000", "--dump-dom", html.resolve().as_uri()],
        capture_output=True, text=True, timeout=CHROMIUM_TIMEOUT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout, proc.stderr


@pytest.mark.skipif(CHROMIUM is None,
                    reason="Chromium is not installed (.ci/run installs Debian chromium)")
@pytest.mark.parametrize("page", ["index.html", "auto_examples/plot_02_forging_dynamics.html"])
def test_chromium_renders_the_page(site, tmp_path, page):
    """The front page and a gallery page render in headless Chromium: a title, the site's
    navigation, an image, no console message (a script error, ``console.error``; ``--v=1``
    makes Chromium log them), and nothing loaded from outside the site (it must work
    offline: a CDN script would fail silently here)."""
    dom, log = _chromium_dom(site / page, tmp_path / "profile")
    assert re.search(r"<title>[^<]*hybrid_pin[^<]*</title>", dom)
    assert 'class="sidebar-tree"' in dom and "Getting started" in dom
    assert re.search(r"<img[^>]+src=", dom)
    console = [line for line in log.splitlines() if ":CONSOLE" in line]
    assert not console, "\n".join(console)
    external = re.findall(r'<(?:script|img|link)[^>]+(?:src|href)="(https?://[^"]+)"', dom)
    assert not external, external
