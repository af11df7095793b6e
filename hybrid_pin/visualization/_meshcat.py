"""meshcat and its msgpack codec, imported on first use (the ``[viz]`` extra).

Nothing in :mod:`hybrid_pin.visualization` imports meshcat when the package is imported; the
functions that draw, record, read or serve a scene call :func:`require_meshcat` or
:func:`require_umsgpack` first, which raise :class:`~hybrid_pin.exceptions.MissingDependencyError`
with the pip command when the extra is not installed.
"""

from __future__ import annotations

import warnings
from types import ModuleType

from hybrid_pin._extras import require_module

__all__ = ["INSTALL_VIZ", "require_meshcat", "require_umsgpack"]

#: how to install what the viewer needs
INSTALL_VIZ = "pip install 'hybrid_pin[viz]'"


def require_meshcat() -> ModuleType:
    """meshcat with its animation, geometry and server modules loaded.

    Imported quietly: its server module trips a pyzmq deprecation warning.

    Raises:
        MissingDependencyError: meshcat is not installed (says how to install it).
    """
    message = f"the viewer needs meshcat, which is not installed: {INSTALL_VIZ}"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for sub in ("animation", "geometry", "servers.zmqserver"):
            require_module(f"meshcat.{sub}", message)
    return require_module("meshcat", message)


def require_umsgpack() -> ModuleType:
    """u-msgpack, the codec of meshcat's commands (installed with meshcat).

    Raises:
        MissingDependencyError: it is not installed (says how to install it).
    """
    return require_module("umsgpack", "reading or recording a meshcat scene needs "
                          "u-msgpack-python (a dependency of meshcat), which is not "
                          f"installed: {INSTALL_VIZ}")
