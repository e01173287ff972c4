"""Shared fixtures for the poise wheel tests.

The numbers the wheel returns are compared against ``reference.py``, an
independent numpy/scipy implementation of DESIGN.md §2-§4 (shared helpers in
``support.py``).  This conftest makes those two modules importable whatever
pytest import mode the test script uses, and provides common fixtures.
"""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from support import PARAM_SETS, to_poise  # noqa: E402


@pytest.fixture(params=list(PARAM_SETS.values()), ids=list(PARAM_SETS.keys()))
def params_pair(request):
    """(poise.Params, reference.RefParams) with identical values."""
    return to_poise(request.param), request.param


@pytest.fixture
def rng():
    """Seeded generator: random inputs are reproducible run to run."""
    return np.random.default_rng(20240601)
