"""Fixtures of the command-line tests."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from _arms import FORGING_YAML


@pytest.fixture()
def spec_copy(tmp_path) -> Path:
    path = tmp_path / "arm.yaml"
    shutil.copyfile(FORGING_YAML, path)
    return path
