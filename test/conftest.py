"""Shared test fixtures. Tests of the core never need ROS."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

try:  # keep torch from fighting the other test processes for the two cores
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass


@pytest.fixture
def tiny():
    from builders import tiny_instance

    return tiny_instance
