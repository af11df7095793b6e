"""Optional dependencies: the one way a missing extra becomes a MissingDependencyError.

The package imports without its extras (sympy, meshcat, matplotlib, mujoco, the study stack);
a module that needs one calls :func:`require_module` when the feature is used, so the user
reads which feature needs what and the pip command, never a bare ImportError.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from hybrid_pin.exceptions import MissingDependencyError

__all__ = ["PLOTS_INSTALL", "require_module", "optional_module", "require_plots"]

#: the pip command that installs matplotlib (the ``[plots]`` extra) for every figure
PLOTS_INSTALL = "pip install 'hybrid_pin[plots]'"


def require_module(name: str, message: str) -> ModuleType:
    """The module ``name`` (dotted names import their packages too).

    Raises:
        MissingDependencyError: ``message`` (what needs it and how to install it), from the
            ImportError.
    """
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise MissingDependencyError(message) from exc


def optional_module(name: str) -> ModuleType | None:
    """The module ``name``, or None when it is not installed (an accelerator the package
    works without: the caller takes its plain path)."""
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


def require_plots(what: str) -> None:
    """Raise MissingDependencyError naming ``what`` (e.g. ``"the workspace plot"``) and the
    pip command unless matplotlib imports: a command calls it before any computing, so a
    missing extra fails in a second, not after minutes."""
    require_module("matplotlib", f"matplotlib is needed for {what}: {PLOTS_INSTALL}")
