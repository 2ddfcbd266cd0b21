"""Shared fixtures: every test starts and ends with an empty py_trees blackboard."""

import pytest

from bt_nav.testing import clear_blackboard

clear = pytest.fixture(autouse=True)(clear_blackboard)
