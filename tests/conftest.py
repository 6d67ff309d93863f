"""Shared fixtures."""

import shutil
import zipfile
from ctypes import byref

import pytest
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.logging import addLoggerProxy

from fmu_helpers import Instance
from runtime_helpers import FIXTURE, MODEL_ID, build_binary

# fmpy formats an FMU's variadic log messages in C (fmpy/logging) and passes the text on to ONE
# process-wide Python logger: the last one given to addLoggerProxy, which fmpy's simulate_fmu(
# logger=...) and our fmu_helpers call with a callback that dies with the run. An FMU later
# instantiated with fmpy's default callbacks (fmpy's own simulate_ssp, in test_ssp) that logs
# then calls freed memory: a segfault that depends on the order the tests ran in. After every
# test that proxy is pointed back at a logger that lives as long as the test process.
PRINT = fmi2CallbackLoggerTYPE(printLogMessage)


@pytest.fixture(autouse=True)
def fmpy_log_proxy_restored():
    yield
    restore = fmi2CallbackFunctions()
    restore.logger = PRINT
    addLoggerProxy(byref(restore))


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


@pytest.fixture(scope="session")
def fmu(tmp_path_factory):
    """The fixture FMU: (path of the .fmu, its extracted folder)."""
    root = tmp_path_factory.mktemp("fmu")
    unzipped = root / MODEL_ID
    build_binary(FIXTURE, unzipped / "binaries" / "linux64" / f"{MODEL_ID}.so")
    shutil.copy(FIXTURE / "modelDescription.xml", unzipped)
    path = root / f"{MODEL_ID}.fmu"
    with zipfile.ZipFile(path, "w") as z:
        for f in unzipped.rglob("*"):
            z.write(f, f.relative_to(unzipped))
    return path, unzipped
