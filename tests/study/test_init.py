"""Tests of hybrid_pin.study as a package: it imports without its extras."""

from __future__ import annotations

from _arms import run_without


def test_package_imports_without_the_extras():
    code = ("import hybrid_pin.study, hybrid_pin.study.runner, hybrid_pin.study.summary\n"
            "import hybrid_pin.cli\n"
            "try:\n    hybrid_pin.study.runner.require_study_extras(dask=False)\n"
            "except hybrid_pin.exceptions.MissingDependencyError as e:\n    print(e)\n")
    res = run_without(["dask", "distributed", "pandas", "pyarrow"], code)
    assert res.returncode == 0, res.stderr
    assert "hybrid_pin[study]" in res.stdout
