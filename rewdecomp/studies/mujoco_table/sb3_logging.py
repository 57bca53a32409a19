"""A logger for Stable-Baselines3 peer runs that writes nothing anywhere.

With ``verbose=0`` and no ``tensorboard_log``, every ``model.learn`` call of SB3 configures a
fresh logger, and ``stable_baselines3.common.logger.configure`` creates an empty folder
``SB3-<date and time>`` in the system's temporary directory for it, one per call: a chunked,
resumable run left hundreds behind. The peer runs report through this project's own records, so
they get a logger with no output formats and no folder.
"""

from __future__ import annotations

from typing import Any

__all__ = ["without_log_folder"]


def without_log_folder(model: Any) -> Any:
    """Give the SB3 ``model`` a logger with no outputs and no folder; returns ``model``."""
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model
