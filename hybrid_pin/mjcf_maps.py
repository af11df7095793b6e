"""Where each Pinocchio coordinate of a robot sits in the MuJoCo model of its MJCF export.

:func:`hybrid_pin.mjcf.build_mjcf` names every MuJoCo joint after its Pinocchio joint; the
replays on MuJoCo (:mod:`hybrid_pin.ocp.replay`, the work-precision benchmark,
``scripts/crosscheck_mujoco.py``) read and write ``qpos``/``qvel`` through these maps.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin._extras import require_module
from hybrid_pin.exceptions import HybridPinError

__all__ = ["joint_addresses"]


def joint_addresses(model: pin.Model, mj_model: Any) -> tuple[np.ndarray, np.ndarray]:
    """(qadr (nq,), dofadr (nv,)): MuJoCo's ``qpos`` and dof address of each Pinocchio q and v
    index of ``model`` (1-DoF joints, matched by name).

    Raises:
        HybridPinError: a joint of ``model`` has no MuJoCo joint of its name (a model not
            exported from this robot).
        MissingDependencyError: MuJoCo is not installed.
    """
    mujoco = require_module("mujoco", "the MuJoCo replay needs mujoco, which is not installed: "
                            "pip install 'hybrid_pin[mujoco]'")
    qadr = np.empty(model.nq, dtype=int)
    dofadr = np.empty(model.nv, dtype=int)
    for j in range(1, model.njoints):
        jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, model.names[j])
        if jid < 0:
            raise HybridPinError(f"joint {model.names[j]!r} is missing in the MuJoCo model")
        qadr[model.idx_qs[j]] = mj_model.jnt_qposadr[jid]
        dofadr[model.idx_vs[j]] = mj_model.jnt_dofadr[jid]
    return qadr, dofadr
