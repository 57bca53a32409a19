"""The replay buffer's memory."""

from __future__ import annotations

import os

import numpy as np
import pytest

from rewdecomp.algos.buffer import ReplayBuffer


def test_an_empty_buffer_commits_no_memory_for_its_capacity():
    """1M transitions of 200-dim observations would be 1.6 GB; an agent loaded to act (a
    harness trial, a policy selection) allocates its buffer and must not pay for it."""

    def resident() -> int:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

    if not os.path.exists("/proc/self/statm"):
        pytest.skip("needs /proc (Linux)")
    before = resident()
    buf = ReplayBuffer(1_000_000, 200, 10, 6)
    assert resident() - before < 50e6
    buf.add(np.ones(200), np.ones(10), np.ones(6), np.ones(200), False)
    assert float(buf.obs[0].sum()) == 200.0 and float(buf.obs[1:100].abs().max()) == 0.0
