"""
Holding forces of the loader crane with a payload
=================================================

:func:`hybrid_pin.statics.compute_holding_forces` gives τ_u at many poses at rest (u̇ = ü = 0)
on the batch route, with a payload at the hook; :func:`~hybrid_pin.statics.force_envelope`
reduces them to each actuator's push and pull. Here the lift cylinder's force over its stroke
for three fold strokes, against its push limit (relief pressure × bore area).
"""

import matplotlib.pyplot as plt
import numpy as np

import hybrid_pin
from hybrid_pin.actuators import effort_bounds
from hybrid_pin.statics import compute_holding_forces, force_envelope

robot = hybrid_pin.load("../../robots/examples/loader_crane/loader_crane.yaml")
lift = np.linspace(0.0, 1.1, 12)  # [m]
folds = [0.1, 0.35, 0.6]  # [m]
U = np.array([[0.0, a, b, 1.0] for b in folds for a in lift])
hold = compute_holding_forces(robot, U, payload=500.0)  # [kg]
lower, upper = effort_bounds(robot)

fig, ax = plt.subplots(figsize=(6, 3.6))
for k, b in enumerate(folds):
    ax.plot(lift, hold.tau[k * len(lift):(k + 1) * len(lift), 1] / 1e3, "o-",
            label=f"fold stroke {b} m")
ax.axhline(upper[1] / 1e3, color="k", ls="--", label="push limit (250 bar)")
ax.set(xlabel="lift stroke [m]", ylabel="lift cylinder force [kN]", title="500 kg at the hook")
ax.legend(fontsize=8)
fig.tight_layout()
env = force_envelope(hold)
print({name: (round(e.push), round(e.pull)) for name, e in env.items()})
