"""
A four-bar linkage from a URDF
==============================

*"How do I write a loop closure for a four-bar in a URDF, and load it?"* A URDF must be a
tree, so the loop is cut at one pin and the cut is recorded in a ``<loop>`` element (the URDF+
convention of Chignoli et al. 2024): the pin as a point on each of its two bodies and its axis.
:func:`hybrid_pin.load` reads it, builds the Pinocchio model with one constraint per loop and
closes it. We check the closed state against Freudenstein's closed form of the four-bar.
"""

# %%
# The linkage: ground pivots A = (0, 0) and D = (d, 0), crank AB of length a (actuated,
# ``independent="true"``), coupler BC of length b, rocker DC of length c, all turning about z.
# The loop is cut at C: the coupler's tip meets the rocker's tip. ``hp:assembly_mode`` picks
# one of the two mirror branches (a loop at a dead centre in the zero configuration, as this
# one, must state it).
import math
import tempfile
from pathlib import Path

import numpy as np

import hybrid_pin

a, b, c, d = 0.10, 0.30, 0.25, 0.28  # [m]


def link(name, length):
    return f"""
  <link name="{name}">
    <inertial><origin xyz="{length / 2} 0 0"/><mass value="1.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="{length**2 / 12}" iyz="0" izz="{length**2 / 12}"/>
    </inertial>
  </link>"""


def joint(name, parent, child, xyz, independent):
    return f"""
  <joint name="{name}" type="revolute" independent="{independent}">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{xyz}"/><axis xyz="0 0 1"/>
    <limit lower="-6.28" upper="6.28" effort="100" velocity="10"/>
  </joint>"""


urdf = f"""<?xml version="1.0"?>
<robot name="four_bar" xmlns:hp="https://hybrid-pin.github.io/ns/hybrid-arm/1">
  <link name="ground"/>{link("crank", a)}{link("coupler", b)}{link("rocker", c)}
  {joint("q_crank", "ground", "crank", "0 0 0", "true")}
  {joint("q_coupler", "crank", "coupler", f"{a} 0 0", "false")}
  {joint("q_rocker", "ground", "rocker", f"{d} 0 0", "false")}
  <loop name="pin_C" type="revolute" hp:assembly_mode="1">
    <predecessor link="coupler"><origin xyz="{b} 0 0"/></predecessor>
    <successor link="rocker"><origin xyz="{c} 0 0"/></successor>
    <axis xyz="0 0 1"/>
  </loop>
</robot>
"""
path = Path(tempfile.mkdtemp()) / "four_bar.urdf"
path.write_text(urdf)
robot = hybrid_pin.load(path)
print("u:", robot.u_names, " z:", robot.z_names)

# %%
# Close the loop at a crank angle and read the rocker angle:
theta = 0.7  # [rad] crank angle
s = robot.assemble([theta])
q = {name: s[robot.model.joints[robot.model.getJointId(name)].idx_q]
     for name in ("q_crank", "q_coupler", "q_rocker")}
print({k: round(float(v), 6) for k, v in q.items()}, "residual", np.abs(robot.residual(s)).max())

# %%
# Freudenstein's equation gives the rocker angle φ of both branches from the crank angle θ:
# K1 cos φ − K2 cos θ + K3 = cos(θ − φ), i.e. A cos φ + B sin φ = C with the coefficients below.
K1, K2, K3 = d / a, d / c, (a**2 - b**2 + c**2 + d**2) / (2 * a * c)
A_, B_, C_ = K1 - math.cos(theta), -math.sin(theta), K2 * math.cos(theta) - K3
r = math.hypot(A_, B_)
phis = [math.atan2(B_, A_) + sgn * math.acos(C_ / r) for sgn in (+1, -1)]


def wrapped(x):
    return (x + math.pi) % (2 * math.pi) - math.pi


gaps = [abs(wrapped(q["q_rocker"] - phi)) for phi in phis]
print("rocker angle", q["q_rocker"], "closed forms", phis)
assert min(gaps) < 1e-9  # the assembled state is one of the two closed-form solutions

# %%
# The other branch is the other solution: the same file with the loop's sign flipped.
mirror = robot.with_assembly_modes({"pin_C": -1})
s_m = mirror.assemble([theta])
q_m = s_m[mirror.model.joints[mirror.model.getJointId("q_rocker")].idx_q]
assert abs(wrapped(q_m - phis[int(np.argmax(gaps))])) < 1e-9
print("mirror branch rocker angle", q_m)
