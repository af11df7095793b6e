"""Poses and motions in the designer's terms: joint values with units, any tree joint (a boom
angle, not only a stroke), tool-point targets; converted to the actuated coordinates u.

=============  ===============================================================================
module         what it owns
=============  ===============================================================================
``values``     the unit parser: ``45deg``, ``0.5rad``, ``0.62m``, ``620mm`` (bare: rad or m)
``convert``    :func:`pose_to_u` (given joints held, loops closed, branches kept) and
               :func:`tool_to_u` (the inverse kinematics, some actuated joints held)
``tables``     CSV poses and trajectories whose columns are any joints with units or a tool
               point (``--poses``, ``--trajectory``)
=============  ===============================================================================
"""

from hybrid_pin.poses.convert import PoseResult, pose_to_u, tool_to_u
from hybrid_pin.poses.tables import (
    TOOL_COLUMNS,
    convert_pose_rows,
    read_pose_columns,
    split_header,
)
from hybrid_pin.poses.values import (
    UNITS,
    Quantity,
    default_u,
    joint_indices,
    joint_values,
    parse_assignment,
    parse_point,
    parse_pose_text,
    parse_quantity,
    parse_rates_text,
    parse_value,
)

__all__ = ["TOOL_COLUMNS", "UNITS", "PoseResult", "Quantity", "convert_pose_rows", "default_u",
           "joint_indices", "joint_values", "parse_assignment", "parse_point", "parse_pose_text",
           "parse_quantity", "parse_rates_text", "parse_value", "pose_to_u", "read_pose_columns",
           "split_header", "tool_to_u"]
