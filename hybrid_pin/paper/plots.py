"""The paper's figures of the forging robot as PNG bytes (matplotlib, the ``[plots]`` extra).

Fig. 8: E(t) and its path; Fig. 9: given vs recovered actuated joints; Fig. 10: the actuator
forces τ_u = [τ1, F12, F22, τ4]. Every figure is drawn on its own Agg canvas (no pyplot state,
no global backend switch). matplotlib is imported only here, inside the functions; a missing
matplotlib raises :class:`~hybrid_pin.exceptions.MissingDependencyError` naming the extra.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from hybrid_pin import _extras
from hybrid_pin._extras import require_plots

__all__ = ["PLOTS_INSTALL", "figure_fig8", "figure_fig9", "figure_fig10", "require_matplotlib"]

#: how to install what this module needs
PLOTS_INSTALL = _extras.PLOTS_INSTALL
DPI_FIG89 = 110   # [dots per inch]
DPI_FIG10 = 120   # [dots per inch]


def require_matplotlib() -> None:
    """Raise MissingDependencyError (with the pip command) unless matplotlib imports.

    The reproductions call it before any computing, so a missing extra fails in a second, not
    after minutes.
    """
    require_plots("the forging figures")


def _new_figure(figsize: tuple[float, float]) -> Any:
    """A matplotlib Figure attached to its own Agg canvas."""
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def _png(fig: Any, dpi: int) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def figure_fig8(t: np.ndarray, E: np.ndarray) -> bytes:
    """Fig. 8: (a) x_E, y_E, z_E [m] over t [s]; (b) the path of E in the world frame.

    Args:
        t: (N,) times [s].
        E: (N, 3) end-effector positions in the world frame [m].
    """
    fig = _new_figure((11, 4.5))
    ax = fig.add_subplot(1, 2, 1)
    for i, lab in enumerate(["$x_E$", "$y_E$", "$z_E$"]):
        ax.plot(t, E[:, i], label=lab)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("end-effector position [m]")
    ax.set_title("(a) $x_E$, $y_E$, $z_E$ over time")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    ax3.plot(E[:, 0], E[:, 1], E[:, 2], color="C3")
    ax3.scatter(*E[0], color="C2", label="t = 0 s")
    ax3.scatter(*E[-1], color="C0", label="t = 15 s")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title("(b) trajectory of E in the workspace")
    ax3.legend()
    fig.suptitle("Forging robot, paper Fig. 8 (hybrid_pin)")
    fig.tight_layout()
    return _png(fig, DPI_FIG89)


def figure_fig9(t: np.ndarray, u: np.ndarray, rec: np.ndarray) -> bytes:
    """Fig. 9: given vs recovered q1 [rad], q12 [m], q22 [m] over t [s].

    Args:
        t: (N,) times [s].
        u: (N, 4) given actuated coordinates [q1, q12, q22, q4].
        rec: (N, 4) recovered by inverse kinematics, same order.
    """
    fig = _new_figure((12, 3.8))
    axes = fig.subplots(1, 3)
    specs = [("$q_1$", "[rad]", 0), ("$q_{12}$", "[m]", 1), ("$q_{22}$", "[m]", 2)]
    for ax, (lab, unit, i) in zip(axes, specs):
        ax.plot(t, u[:, i], lw=3, alpha=0.5, label=f"given {lab}")
        ax.plot(t, rec[:, i], "k--", lw=1.2, label=f"recovered {lab}$^*$")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{lab} {unit}")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle("Forging robot, paper Fig. 9: given vs recovered actuated joints "
                 f"(max error {np.max(np.abs(rec[:, :3] - u[:, :3])):.1e})")
    fig.tight_layout()
    return _png(fig, DPI_FIG89)


def figure_fig10(t: np.ndarray, tau: np.ndarray) -> bytes:
    """Fig. 10: (a) F12, F22 [N] and (b) τ1, τ4 [N·m] over t [s].

    Args:
        t: (N,) times [s].
        tau: (N, 4) actuator forces [τ1, F12, F22, τ4].
    """
    fig = _new_figure((11, 4.2))
    ax_f, ax_t = fig.subplots(1, 2)
    ax_f.plot(t, tau[:, 1], label="F12 (cylinder θ1)")
    ax_f.plot(t, tau[:, 2], label="F22 (cylinder θ2)")
    ax_f.set_xlabel("t [s]")
    ax_f.set_ylabel("force [N]")
    ax_f.set_title("(a) cylinder forces F12, F22")
    ax_f.legend()
    ax_f.grid(True, alpha=0.3)
    ax_t.plot(t, tau[:, 0], label="τ1 (column q1)")
    ax_t.plot(t, tau[:, 3], label="τ4 (gripper q4)")
    ax_t.set_xlabel("t [s]")
    ax_t.set_ylabel("torque [N·m]")
    ax_t.set_title("(b) joint torques τ1, τ4")
    ax_t.legend()
    ax_t.grid(True, alpha=0.3)
    fig.suptitle("Forging robot, inverse dynamics along the Fig. 10 input")
    fig.tight_layout()
    return _png(fig, DPI_FIG10)
