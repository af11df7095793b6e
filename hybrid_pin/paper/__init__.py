"""The paper's experiments on its forging robot, reproduced (Chu et al. 2020, Section 4).

* :mod:`~hybrid_pin.paper.robot`: the shipped description (``forging.yaml``) and the inputs;
* :mod:`~hybrid_pin.paper.kinematics`: Figs. 8-9 (assembly along u(t), inverse kinematics);
* :mod:`~hybrid_pin.paper.dynamics`: Fig. 10 (actuator and pin forces, Eqs. 10 and 17);
* :mod:`~hybrid_pin.paper.plots`: the figures (matplotlib, ``pip install 'hybrid_pin[plots]'``).
"""

from hybrid_pin.paper.dynamics import DYNAMICS_FILES, DYNAMICS_HEADER, reaction_columns, run_dynamics
from hybrid_pin.paper.kinematics import KINEMATICS_FILES, KINEMATICS_HEADER, csv_text, run_kinematics
from hybrid_pin.paper.plots import PLOTS_INSTALL, require_matplotlib
from hybrid_pin.paper.robot import (
    FORGING_U_NAMES,
    T_END,
    forging_spec_path,
    kinematic_input,
    load_forging,
    paper_input,
)

__all__ = [
    "DYNAMICS_FILES",
    "DYNAMICS_HEADER",
    "FORGING_U_NAMES",
    "KINEMATICS_FILES",
    "KINEMATICS_HEADER",
    "PLOTS_INSTALL",
    "T_END",
    "csv_text",
    "forging_spec_path",
    "kinematic_input",
    "load_forging",
    "paper_input",
    "reaction_columns",
    "require_matplotlib",
    "run_dynamics",
    "run_kinematics",
]
