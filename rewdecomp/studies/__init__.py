"""The paper's studies, built on the library's public API and kept apart from it:
:mod:`rewdecomp.studies.aida` (the AIDA challenge harness, policy selection, training reports
and analyses) and :mod:`rewdecomp.studies.mujoco_table` (the MuJoCo comparison's runner, its
reports and the Stable-Baselines3 peer runs)."""
