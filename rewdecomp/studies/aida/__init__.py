"""The AIDA study: the paper's challenges (push, obstacle, slope) and what counts as walking
(:mod:`~rewdecomp.studies.aida.challenges`, :mod:`~rewdecomp.studies.aida.gait_metrics`),
reward analysis, policy selection, training reports, failure, noise and deployment tables."""
