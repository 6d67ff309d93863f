"""Shared fixtures."""

import pytest

from fmu_helpers import Instance


@pytest.fixture
def instance(tmp_path):
    made = []

    def make(name, kind="CoSimulation"):
        made.append(Instance(name, kind, tmp_path / f"{name}-{len(made)}"))
        return made[-1]

    yield make
    for item in made:
        try:
            item.fmu.terminate()
        except Exception:
            pass
        item.fmu.freeInstance()
