"""Cost residuals on any frame of the tree, through the loops, for crocoddyl.

:class:`ResidualModelFramePositionMinimal`: r = p_frame(s(u)) − p_ref (3,) [m], the world
position of a Pinocchio frame (the gripper point E, the bucket tip, any body) at the
configuration assembled for u; its Jacobian R_x = [∂p/∂u, 0] with ∂p/∂u = J_frame(s) R
(world-aligned, :func:`hybrid_pin.frames.frame_kinematics`: the one owner of a frame's
position and Jacobian through the loops). Use it in a ``crocoddyl.CostModelResidual`` on the
problem's :class:`~hybrid_pin.ocp.state.MinimalState` like crocoddyl's own residuals.
"""

from __future__ import annotations

import numpy as np

from hybrid_pin._validate import vector
from hybrid_pin.exceptions import ConcurrentUseError, HybridPinError, MissingReferenceError
from hybrid_pin.frames import frame_kinematics
from hybrid_pin.ocp._croco import crocoddyl
from hybrid_pin.ocp.state import MinimalState

__all__ = ["ResidualModelFramePositionMinimal", "ResidualDataFramePositionMinimal"]


class ResidualModelFramePositionMinimal(crocoddyl.ResidualModelAbstract):
    """r = p_frame(u) − p_ref [m], world axes (see the module docstring).

    Args:
        state: the problem's :class:`MinimalState`.
        frame: a Pinocchio frame of the robot (``robot.model.frames``), e.g. ``"E"``.
        reference: (3,) p_ref [m], world frame.
        nu: the control dimension (default n).

    Raises:
        MissingReferenceError: no frame of that name (listing the frames).
        ValueError: ``reference`` is not 3 finite numbers.
    """

    def __init__(self, state: MinimalState, frame: str, reference, nu: int | None = None
                 ) -> None:
        crocoddyl.ResidualModelAbstract.__init__(self, state, 3, state.n if nu is None else nu,
                                                 True, False, False)
        self.hstate = state
        self.frame = frame
        model = state.robot.model
        if not isinstance(frame, str) or not model.existFrame(frame):  # now, not in a solver
            raise MissingReferenceError("frame", frame, [f.name for f in model.frames])
        self.reference = vector("reference", reference, 3, " [m], world frame")

    def calc(self, data: ResidualDataFramePositionMinimal, x: np.ndarray,
             u: np.ndarray | None = None) -> None:
        """r into ``data.r`` (the frame's Jacobian kept for :meth:`calcDiff`)."""
        st = self.hstate
        q = x[:st.n]
        try:
            fk = frame_kinematics(st.robot, self.frame, q, guess=st.assemble(q))
        except ConcurrentUseError:  # a second thread: an error, never a NaN
            raise
        except HybridPinError as exc:  # a trial state that does not assemble: NaN, rejected
            st.reject(exc)
            data.r[:] = np.nan
            data.jacobian, data.at = None, None
            return
        data.r[:] = fk.position - self.reference
        data.jacobian, data.at = fk.position_jacobian, np.array(q, dtype=float)

    def calcDiff(self, data: ResidualDataFramePositionMinimal, x: np.ndarray,  # noqa: N802
                 u: np.ndarray | None = None) -> None:
        """R_x = [J_frame R, 0] (R_u = 0)."""
        n = self.hstate.n
        if data.at is None or not np.array_equal(data.at, x[:n]):
            self.calc(data, x, u)
        data.Rx[:, :n] = data.jacobian
        data.Rx[:, n:] = 0.0

    def createData(self, collector) -> ResidualDataFramePositionMinimal:  # noqa: N802
        """A data object (``collector``: crocoddyl's data collector, unused)."""
        return ResidualDataFramePositionMinimal(self, collector)


class ResidualDataFramePositionMinimal(crocoddyl.ResidualDataAbstract):
    """The data of :class:`ResidualModelFramePositionMinimal`: ``jacobian`` (3, n) ∂p/∂u at
    ``at`` (the u of the last ``calc``)."""

    def __init__(self, model: ResidualModelFramePositionMinimal, collector) -> None:
        crocoddyl.ResidualDataAbstract.__init__(self, model, collector)
        self.jacobian: np.ndarray | None = None
        self.at: np.ndarray | None = None
