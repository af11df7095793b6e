"""Fixtures of the study tests."""

from __future__ import annotations

import pytest
from distributed import Client


@pytest.fixture
def dask_client(dask_cluster):
    with Client(dask_cluster) as cl:
        yield cl
