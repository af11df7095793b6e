"""External loads on the tree: wrenches at named frames and a payload mass at the end effector.

Symbols (Chu et al. 2020, Eq. 10 with an external term; configuration order):

===========  ====================================================================  =========
symbol       meaning                                                               equation
===========  ====================================================================  =========
F_f          (6,) wrench [N, N·m] (force; moment) applied to the body of frame f,
             at the origin of f, in the axes of the world or of f
J_f          (6, nq) frame Jacobian of f at its origin (pin LOCAL_WORLD_ALIGNED
             for ``reference="world"``, LOCAL for ``"local"``): v_f = J_f ṡ
τ_ext        Σ_f J_fᵀ F_f, the generalized force of the loads                      (10)
τ_u          Rᵀ (rnea(s, ṡ, s̈) - τ_ext)                                            (17)
===========  ====================================================================  =========

With loads, Eq. (10) reads ``M s̈ + C ṡ + g + Jᵀ λ = τ + τ_ext`` and Eq. (17)
``M̄ ü + C̄ u̇ + Ḡ = τ_u + Rᵀ τ_ext``. A payload of mass m [kg] is a point mass at the origin of
the end-effector frame: its inertia is added to the body that carries that frame in a copy of
the Pinocchio model (:func:`build_payload_model`), so its weight and its inertia enter M, C ṡ
and g exactly.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from hybrid_pin.reduction._engine import DynamicsEngine

__all__ = ["ExternalLoad", "REFERENCES", "ResolvedLoads", "resolve_loads",
           "build_payload_model", "check_payload", "PayloadModels", "use_loads"]

#: the frames a load may be expressed in -> Pinocchio's reference frame of the Jacobian
REFERENCES = {"world": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
              "local": pin.ReferenceFrame.LOCAL}


def _triple(name: str, value) -> tuple[float, float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"ExternalLoad.{name} = {value!r}: expected 3 numbers") from exc
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"ExternalLoad.{name} = {value!r}: expected 3 finite numbers")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclass(frozen=True)
class ExternalLoad:
    """A constant wrench applied to the body of a named Pinocchio frame, at the frame's origin.

    Attributes:
        frame: name of a frame of the robot's Pinocchio model (a link's body frame, the
            end-effector link, a joint frame...); the wrench acts on the body carrying it.
        force: (3,) force [N] applied to that body at the frame origin.
        moment: (3,) moment [N·m] applied to that body.
        reference: the axes ``force`` and ``moment`` are expressed in: ``"world"`` (world axes,
            the vectors stay fixed in space as the arm moves: a tool force, a weight) or
            ``"local"`` (the axes of ``frame``: the vectors turn with the body).
    """

    frame: str
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    moment: tuple[float, float, float] = (0.0, 0.0, 0.0)
    reference: str = "world"

    def __post_init__(self) -> None:
        if not isinstance(self.frame, str) or not self.frame:
            raise ValueError(f"ExternalLoad.frame = {self.frame!r}: expected a frame name")
        if self.reference not in REFERENCES:
            raise ValueError(f"ExternalLoad.reference = {self.reference!r} (frame "
                             f"{self.frame!r}): expected one of {sorted(REFERENCES)}")
        object.__setattr__(self, "force", _triple("force", self.force))
        object.__setattr__(self, "moment", _triple("moment", self.moment))

    @property
    def wrench(self) -> np.ndarray:
        """(6,) [force; moment] [N, N·m] in the axes of ``reference``."""
        return np.array(self.force + self.moment)


class ResolvedLoads:
    """Loads bound to a model: frame ids, Jacobian references and wrenches (built once per call).

    Args:
        model: the Pinocchio model the frames belong to.
        loads: the :class:`ExternalLoad` list.
    """

    def __init__(self, model: pin.Model, loads: Sequence[ExternalLoad]) -> None:
        self.items: list[tuple[int, pin.ReferenceFrame, np.ndarray]] = []
        for i, ld in enumerate(loads):
            if not isinstance(ld, ExternalLoad):
                raise TypeError(f"loads[{i}] = {ld!r}: expected an ExternalLoad")
            if not model.existFrame(ld.frame):
                names = [f.name for f in model.frames]
                raise ValueError(f"loads[{i}].frame = {ld.frame!r} is not a frame of the "
                                 f"model; valid frames: {names}")
            self.items.append((model.getFrameId(ld.frame), REFERENCES[ld.reference],
                               ld.wrench))
        #: the wrenches stacked (6 k,) and a buffer for the k frame Jacobians stacked (k > 1)
        self.w = np.concatenate([w for _, _, w in self.items]) if self.items else np.zeros(0)
        self._jac = np.zeros((self.w.shape[0], model.nv))

    def jacobians(self, model: pin.Model, data: pin.Data, s: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(J, w) with τ_ext = Jᵀ w: J (6 k, nq) the k frame Jacobians J_f(s) stacked
        (C-contiguous; valid until the next call), w = ``self.w`` (uses ``data``)."""
        if len(self.items) == 1:
            fid, ref, _ = self.items[0]
            return np.ascontiguousarray(pin.computeFrameJacobian(model, data, s, fid, ref)), self.w
        for k, (fid, ref, _) in enumerate(self.items):
            self._jac[6 * k:6 * k + 6] = pin.computeFrameJacobian(model, data, s, fid, ref)
        return self._jac, self.w

    def generalized_force(self, model: pin.Model, data: pin.Data, s: np.ndarray) -> np.ndarray:
        """(nq,) τ_ext = Σ J_f(s)ᵀ F_f [N·m, N] at configuration s (uses ``data``)."""
        jac, w = self.jacobians(model, data, s)
        return w @ jac


def resolve_loads(model: pin.Model, loads: Sequence[ExternalLoad] | ResolvedLoads | None
                  ) -> ResolvedLoads | None:
    """The loads bound to ``model``, or None for none (the unloaded route, unchanged); loads
    already resolved are returned as they are."""
    if loads is None or isinstance(loads, ResolvedLoads):
        return loads
    if isinstance(loads, ExternalLoad):
        loads = [loads]
    loads = list(loads)
    return ResolvedLoads(model, loads) if loads else None


def check_payload(payload) -> float | None:
    """The payload mass [kg] as a float, None for none (None or 0); ValueError otherwise."""
    if payload is None:
        return None
    try:
        m = float(payload)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"payload = {payload!r}: expected a mass [kg]") from exc
    if not (math.isfinite(m) and m >= 0.0):
        raise ValueError(f"payload = {payload!r}: expected a finite mass >= 0 [kg]")
    return m if m > 0.0 else None


def build_payload_model(model: pin.Model, frame_id: int, mass: float) -> pin.Model:
    """A copy of ``model`` with a point mass [kg] at the origin of frame ``frame_id`` added to
    the inertia of the body (joint) that carries the frame; ``model`` is not changed."""
    out = pin.Model(model)
    frame = model.frames[frame_id]
    point = pin.Inertia(mass, np.zeros(3), np.zeros((3, 3)))  # in the frame, at its origin
    out.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] \
        + frame.placement.act(point)
    return out


class PayloadModels:
    """Copies of a model with a payload at its end-effector frame, made once per mass, and the
    loads of the last per-state call bound to their model.

    Args:
        model: the robot's Pinocchio model (never changed).
        ee_frame: id of the end-effector frame (where the point mass sits).
    """

    def __init__(self, model: pin.Model, ee_frame: int) -> None:
        self.model = model
        self.ee_frame = ee_frame
        self.cache: dict[float, tuple[pin.Model, pin.Data]] = {}
        self._seen: tuple[pin.Model, tuple, ResolvedLoads | None] | None = None  # (bind)
        self._last: tuple[pin.Model, float, tuple[pin.Model, pin.Data]] | None = None  # (tree)

    def tree(self, model: pin.Model, data: pin.Data, payload) -> tuple[pin.Model, pin.Data]:
        """The tree of a per-state call: (model, data) as given for no payload (None or 0),
        else the copy carrying ``payload`` [kg] (:meth:`get`; ValueError for a bad mass)."""
        if payload is None:
            return model, data
        last = self._last  # (a controller passes the same mass every tick: checked once)
        if last is not None and type(payload) is float and last[0] is model and payload == last[1]:
            return last[2]
        mass = check_payload(payload)
        tree = (model, data) if mass is None else self.get(mass)
        if type(payload) is float:
            self._last = (model, payload, tree)
        return tree

    def bind(self, model: pin.Model, loads) -> ResolvedLoads | None:
        """``loads`` bound to ``model`` (:func:`resolve_loads`); the loads of the last call are
        kept while they are equal and the model is the same (a controller passes the same tool
        wrench every tick)."""
        if loads is None or isinstance(loads, ResolvedLoads):
            return loads
        key = (loads,) if isinstance(loads, ExternalLoad) else tuple(loads)
        seen = self._seen
        if seen is not None and seen[0] is model and seen[1] == key:
            return seen[2]
        ext = resolve_loads(model, key)
        self._seen = (model, key, ext)
        return ext

    def get(self, mass: float) -> tuple[pin.Model, pin.Data]:
        """(model, data) with a point mass ``mass`` [kg] at the end effector."""
        if mass not in self.cache:
            if len(self.cache) >= 16:  # a bounded cache: a sweep over masses stays small
                self.cache.pop(next(iter(self.cache)))
            loaded = build_payload_model(self.model, self.ee_frame, mass)
            self.cache[mass] = (loaded, loaded.createData())
        return self.cache[mass]


@contextlib.contextmanager
def use_loads(dyn: DynamicsEngine, loads=None, payload=None) -> Iterator[ResolvedLoads | None]:
    """Within the block, ``dyn.model``/``dyn.data`` (a ReducedDynamics' engine) carry the payload
    [kg] at the end effector (a model copy from ``dyn.payloads``, cached per mass); yields
    the loads bound to the model (None for none). Without a payload nothing is swapped."""
    mass = check_payload(payload)
    ext = resolve_loads(dyn.model, loads)
    if mass is None:
        yield ext
        return
    base = dyn.model, dyn.data
    dyn.model, dyn.data = dyn.payloads.get(mass)
    try:
        yield ext
    finally:
        dyn.model, dyn.data = base
