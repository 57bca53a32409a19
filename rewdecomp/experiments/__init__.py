"""Moved to :mod:`rewdecomp.studies.mujoco_table` (the MuJoCo-table study: grids of runs,
locally or on Ray, and reports); this package stays an alias of it."""

from rewdecomp.studies.mujoco_table import *  # noqa: F403
from rewdecomp.studies.mujoco_table import __all__  # noqa: F401
