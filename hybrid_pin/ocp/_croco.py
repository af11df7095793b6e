"""Package-private: crocoddyl, imported once for :mod:`hybrid_pin.ocp` (the ``[ocp]`` extra).

The action model and the residuals of :mod:`hybrid_pin.ocp` subclass crocoddyl's abstract
models, so crocoddyl is needed when the package is imported; without it the import raises
:class:`~hybrid_pin.exceptions.MissingDependencyError` with its pip command (the rest of
hybrid_pin imports and runs without it).
"""

from __future__ import annotations

from typing import Any

from hybrid_pin._extras import require_module

__all__ = ["OCP_INSTALL", "crocoddyl"]

#: the pip command of the extra
OCP_INSTALL = "pip install 'hybrid_pin[ocp]'"

#: the crocoddyl module (typed Any: it ships no stubs, and the models subclass its classes)
crocoddyl: Any = require_module("crocoddyl", "optimal control (hybrid_pin.ocp, hybrid-pin optimize) "
                                        f"needs crocoddyl, which is not installed: {OCP_INSTALL}")
