"""Moved to :mod:`rewdecomp.studies.mujoco_table.merge` (the MuJoCo-table study, apart
from the library); this name stays an alias of that module."""

import sys

from rewdecomp.studies.mujoco_table import merge as _moved

sys.modules[__name__] = _moved
