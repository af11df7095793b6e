"""Tests of hybrid_pin._validate.vector's lazy message part: ``what`` may be a callable, built
only when a message is (the fast path of a well-formed array never calls it), and the error
then names the field, the expected shape and what the callable returned. Oracles: a call
counter, the message text, and robot.assemble's error for a u of the wrong length with a
guess (the per-state route that passes a callable), which names the actuated joints."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import forging

from hybrid_pin._validate import vector
from hybrid_pin.paper import paper_input


def test_a_callable_what_is_built_only_for_a_message():
    calls: list[int] = []

    def what() -> str:
        calls.append(1)
        return " for ['a', 'b']"

    good = np.array([1.0, 2.0])
    assert vector("u", good, 2, what) is good and calls == []
    with pytest.raises(ValueError, match=r"u has shape \(3,\); expected \(2,\) for \['a', 'b'\]"):
        vector("u", [1.0, 2.0, 3.0], 2, what)
    assert calls == [1]


@pytest.mark.hostile
def test_assemble_with_a_guess_names_the_actuated_joints_for_a_bad_u():
    robot = forging().copy()
    guess = robot.assemble(paper_input(np.array([0.0]))[0][0])
    with pytest.raises(ValueError, match=rf"u has shape \(1,\); expected \({robot.n_u},\) for "
                                         rf".*{robot.u_names[0]}"):
        robot.assemble(np.zeros(1), guess=guess)
