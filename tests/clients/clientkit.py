"""Helpers of the client-library tests: import a client or skip, finiteness checks."""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
"""The repository root (the folder of ``pyproject.toml``)."""

REQUIRE_ENV = "UAV_FORMATION_REQUIRE_CLIENTS"
"""Comma-separated extras (``clients,rllib``) whose libraries must be there: ``make test``
sets it, so that a missing library fails there instead of passing as a skip."""


def client(module: str, extra: str) -> ModuleType:
    """Import a client library, or skip the calling test module without it.

    Where :data:`REQUIRE_ENV` names ``extra`` (``make test`` names every extra installed in
    the venv it runs in), a missing library is an ``ImportError`` instead.

    Args:
        module: the module to import, e.g. ``"torchrl"``.
        extra: the extra of this project that installs it (named in the skip reason).
    """
    if extra in os.environ.get(REQUIRE_ENV, "").split(","):
        return importlib.import_module(module)
    return pytest.importorskip(module, reason=f"needs the '{extra}' extra")


def all_finite(*values: Any) -> bool:
    """True when every value (arrays, tensors, numbers) holds only finite numbers."""
    for v in values:
        arr = v.detach().cpu().numpy() if hasattr(v, "detach") else np.asarray(v)
        if not np.all(np.isfinite(arr)):
            return False
    return True
