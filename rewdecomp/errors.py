"""The library's own error kinds. Each also derives from the built-in error it refines, so
``except ValueError`` still catches a bad decomposition; ``except RewdecompError`` catches them
all (the ``rewdecomp`` command prints them and exits with status 2). No imports: every layer
may raise these (the signal module is imported only to name a signal)."""

from __future__ import annotations


class RewdecompError(Exception):
    """Base of every error rewdecomp raises about its input."""


class DecompositionError(RewdecompError, ValueError):
    """A decomposition was declared wrongly or does not fit the environment's steps."""


class ConfigError(RewdecompError, ValueError):
    """An unknown key, a value of the wrong type or outside its range, contradictory settings,
    or a setting an algorithm fixes."""


class EnvError(RewdecompError, ValueError):
    """An env cannot be made: an unknown id, a module or object that does not import."""


class CheckpointError(RewdecompError, RuntimeError):
    """A checkpoint is missing, truncated, corrupt or of another kind."""


class SnapshotUnsupportedError(RewdecompError, TypeError):
    """The env (or a wrapper around it) holds state that rewdecomp cannot capture."""


class RunFolderInUseError(RewdecompError, RuntimeError):
    """Another live process trains in this run folder."""


class WriteError(RewdecompError, OSError):
    """A checkpoint, metrics or result file could not be written (no space, no permission, a
    vanished folder); the file it would have replaced is left as it was. The ``rewdecomp``
    command prints it on one line and exits with status 1."""


class TrainingStoppedError(Exception):
    """Training stopped on a signal (SIGTERM, SIGINT) after writing a checkpoint.

    ``signum`` is the signal, ``step`` the env step of the checkpoint, ``logdir`` the run folder
    (None without one). The ``rewdecomp`` command exits with 128 + ``signum``."""

    def __init__(self, signum: int, step: int, logdir: object = None) -> None:
        self.signum, self.step, self.logdir = int(signum), int(step), logdir
        super().__init__(self.describe())

    def describe(self, continues: str = "`--resume` continues") -> str:
        """The stop in one line, with what ``continues`` the run folder where there is one."""
        where = f"; {continues} {self.logdir}" if self.logdir is not None else ""
        return f"stopped by {self.signal_name} at step {self.step:,}{where}"

    @property
    def signal_name(self) -> str:
        return _signal_name(self.signum)

    @property
    def exit_status(self) -> int:
        return 128 + self.signum


def report_stop(
    prog: str, exc: TrainingStoppedError | WriteError, continues: str | None = None
) -> int:
    """What a command does with a stop signal or a failed write that ended its run: print one
    line to stderr, ``prog: stopped by SIGTERM at step N; ...`` or ``prog: error: ...``, and
    return the exit status (128 + the signal, or 1). ``continues``: how this command continues
    a stopped run, for a command without ``--resume`` (its run folder follows)."""
    import sys

    if isinstance(exc, TrainingStoppedError):
        line = exc.describe(continues) if continues and exc.logdir is not None else str(exc)
        print(f"{prog}: {line}", file=sys.stderr)
        return exc.exit_status
    print(f"{prog}: error: {exc}", file=sys.stderr)
    return 1


def _signal_name(signum: int) -> str:
    import signal

    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


class RewdecompWarning(UserWarning):
    """Something the user should know about a run: a budget that makes no update, a resume that
    cannot continue the envs' episodes exactly."""
