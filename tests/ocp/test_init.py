"""hybrid_pin.ocp without crocoddyl: a MissingDependencyError naming the extra's pip command
(and the rest of the package still imports)."""

from __future__ import annotations

import pytest
from _arms import run_without


@pytest.mark.hostile
def test_missing_crocoddyl_is_a_clear_error():
    code = ("import hybrid_pin\n"
            "from hybrid_pin.exceptions import MissingDependencyError\n"
            "try:\n"
            "    import hybrid_pin.ocp\n"
            "except MissingDependencyError as exc:\n"
            "    print('MDE', exc)\n")
    out = run_without(["crocoddyl"], code)
    assert out.returncode == 0, out.stderr
    assert "MDE" in out.stdout and "crocoddyl" in out.stdout
    assert "pip install 'hybrid_pin[ocp]'" in out.stdout
