"""The replay buffer's memory."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

#: Creates a buffer of 1M transitions with 200-dim observations (1.6 GB were every page
#: committed) and prints how much the process's resident memory grew, in bytes; then checks a
#: written row and the zeros around it.
PROBE = """
import os
import numpy as np
from rewdecomp.algos.buffer import ReplayBuffer

def resident():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

before = resident()
buf = ReplayBuffer(1_000_000, 200, 10, 6)
grown = resident() - before
buf.add(np.ones(200), np.ones(10), np.ones(6), np.ones(200), False)
assert float(buf.obs[0].sum()) == 200.0 and float(buf.obs[1:100].abs().max()) == 0.0
print(grown)
"""


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc (Linux)")
def test_an_empty_buffer_commits_no_memory_for_its_capacity():
    """An agent loaded to act (a harness trial, a policy selection) allocates its buffer and
    must not pay for it: memory is committed as transitions are written. A fresh process, so
    that no other test's memory moves the reading."""
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert int(out.stdout.split()[-1]) < 50e6
