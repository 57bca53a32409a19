import os
import warnings

# One torch thread per test process (and, through the environment, per subprocess the tests
# start): the networks here are tiny, and two OpenMP threads on a machine whose other core is
# busy spend most of their time waiting for each other (the suite took 63 min beside one
# training with two threads, 11 min with one; a quiet machine ran it in about 12 min with two).
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import pytest
import torch

torch.set_num_threads(1)

warnings.filterwarnings("ignore", message=".*is out of date.*")


@pytest.fixture(autouse=True)
def _quiet_gym_warnings():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*is out of date.*")
        yield
