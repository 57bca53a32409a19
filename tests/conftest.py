import warnings

import pytest

warnings.filterwarnings("ignore", message=".*is out of date.*")


@pytest.fixture(autouse=True)
def _quiet_gym_warnings():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*is out of date.*")
        yield
