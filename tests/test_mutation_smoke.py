"""The mutation smoke test (scripts/mutation_smoke.py) as a slow test: every mutation of its
default list is killed by the tests it names (about 75 s on 2 cores; ``pytest -m slow``)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
from _arms import ROOT


def _script():
    spec = importlib.util.spec_from_file_location("mutation_smoke",
                                                  ROOT / "scripts" / "mutation_smoke.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["mutation_smoke"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def test_mutation_list_fragments_occur_once() -> None:
    """Cheap guard for the default run: every mutation still targets one line of the source."""
    for m in _script().MUTATIONS:
        text = (ROOT / m.path).read_text(encoding="utf-8")
        assert text.count(m.old) == 1, (m.name, m.path)


@pytest.mark.slow
def test_every_mutation_is_killed(tmp_path: Path) -> None:
    script = _script()
    assert script.main(["--json", str(tmp_path / "mutation_smoke.json")]) == 0
