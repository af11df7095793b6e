"""The README's two commands and .ci/run stay in step; its Python example runs."""

from __future__ import annotations

import re

from _arms import ROOT


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    quick = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.+?)\n```", quick, flags=re.S)


def test_quick_start_has_exactly_two_commands():
    cmds = _readme_commands()
    assert len(cmds) == 2
    assert "hybrid-pin forging" in cmds[0]
    assert "pytest" in cmds[1]
    for cmd in cmds:
        assert "python3 -m venv" in cmd and "pip install" in cmd


def test_ci_runs_exactly_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()
    assert ci[-1].strip() == _readme_commands()[1].strip()
    assert "rm -rf .venv" in "\n".join(ci)  # a fresh environment every run


def test_readme_python_example_runs(monkeypatch):
    """The README's Python example runs from the repository's root as printed (the guide's
    own blocks run in tests/docs/test_guide.py, the descriptions moved there with the text)."""
    monkeypatch.chdir(ROOT)
    text = (ROOT / "README.md").read_text()
    (block,) = re.findall(r"```python\n(.+?)\n```", text, flags=re.S)
    namespace: dict = {"__name__": "__readme__"}
    exec(compile(block, "README.md", "exec"), namespace)
    # the example's own last line: the simulated loops stay closed (assembly tolerance)
    assert abs(namespace["run"].residual).max() < 1e-12


def test_readme_names_the_docs_build_command():
    """The README and the install page give the same command, building into docs/_build/html."""
    readme = (ROOT / "README.md").read_text()
    install = (ROOT / "docs" / "getting-started" / "install.md").read_text()
    cmd = [c for c in re.findall(r"```bash\n(.+?)\n```", readme, flags=re.S) if "sphinx" in c]
    assert len(cmd) == 1 and cmd[0].endswith("docs docs/_build/html") and cmd[0] in install
