"""Moved to :mod:`rewdecomp.studies.mujoco_table.sb3_logging` (the MuJoCo-table study, apart
from the library); this name stays an alias of that module."""

import sys

from rewdecomp.studies.mujoco_table import sb3_logging as _moved

sys.modules[__name__] = _moved
