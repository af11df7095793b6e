"""
Workspace of the mini excavator, coloured by the dead-centre margin
===================================================================

:func:`hybrid_pin.workspace.compute_workspace` sweeps the boom and stick strokes (swing and
bucket held) over their limits ∩ the loops' closable ranges, assembles every grid point on the
batch route and records the tool point, σ_min(J_z) (how far from a dead centre) and each loop's
transmission angle. ``hybrid-pin workspace`` writes the same as CSV, JSON and PNG.
"""

import matplotlib.pyplot as plt
import numpy as np

import hybrid_pin
from hybrid_pin.workspace import compute_workspace

robot = hybrid_pin.load("../../robots/examples/mini_excavator/mini_excavator.yaml")
ws = compute_workspace(robot, grid=7, fix={"q1": 0.0, "q4": -0.5})
ok = ws.reachable
fig, ax = plt.subplots(figsize=(5.5, 4))
sc = ax.scatter(ws.tool[ok, 0], ws.tool[ok, 2], c=ws.sigma_min[ok], cmap="viridis")
fig.colorbar(sc, label="σ_min(J_z)")
ax.set(xlabel="tool x [m]", ylabel="tool z [m]", aspect="equal",
       title=f"{ok.sum()} of {ok.size} grid points reachable")
fig.tight_layout()
print("smallest transmission angle [deg]:", np.nanmin(ws.transmission[ok]).round(1))
