"""Classical controllers: the ZMP preview-control walker for the AIDA biped."""

from rewdecomp.control.zmp import GaitParams, ZMPWalker, leg_ik, preview_gains, solve_dare

__all__ = ["GaitParams", "ZMPWalker", "leg_ik", "preview_gains", "solve_dare"]
