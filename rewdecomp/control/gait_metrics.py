"""Moved to :mod:`rewdecomp.studies.aida.gait_metrics` (the AIDA study, apart from the
library); this name stays an alias of that module."""

import sys

from rewdecomp.studies.aida import gait_metrics as _moved

if __name__ == "__main__":
    sys.exit(_moved.main())
sys.modules[__name__] = _moved
