"""Experiment grids: many (algorithm, env, seed) runs, locally or on a Ray cluster, and reports."""

from rewdecomp.studies.iqm import iqm, iqm_ci
from rewdecomp.studies.mujoco_table.grid import (
    BUDGETS,
    Budget,
    RunSpec,
    make_grid,
    run_grid,
    run_one,
)
from rewdecomp.studies.mujoco_table.report import load_results, write_report

__all__ = [
    "BUDGETS",
    "Budget",
    "RunSpec",
    "iqm",
    "iqm_ci",
    "load_results",
    "make_grid",
    "run_grid",
    "run_one",
    "write_report",
]
