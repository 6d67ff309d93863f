"""The one compiled part of the Python package: the co-simulation stepping loop
(pvard_cosim/master/stepper.c), a plain C shared library loaded with ctypes. Everything else is
declared in pyproject.toml."""

import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


class SharedLibrary(build_ext):
    """Builds C libraries without the Python API: no PyInit_ export, a plain file name."""

    def get_export_symbols(self, ext):
        return []

    def get_ext_filename(self, fullname):
        suffix = {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")
        return fullname.replace(".", "/") + suffix


setup(
    ext_modules=[Extension("pvard_cosim.master._stepper", ["pvard_cosim/master/stepper.c"],
                           include_dirs=["pvard_cosim/fmu/runtime"],
                           extra_compile_args=[] if sys.platform == "win32" else
                           ["-std=c11", "-O2", "-Wall", "-Wextra", "-fvisibility=hidden"])],
    cmdclass={"build_ext": SharedLibrary},
)
