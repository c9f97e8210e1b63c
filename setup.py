"""The compiled kernel (stability/_kernel.cpp, the bindings, and the headers of stability/kernel/
it includes); everything else is in pyproject.toml."""

from glob import glob

from pybind11.setup_helpers import Pybind11Extension
from setuptools import setup

setup(ext_modules=[Pybind11Extension("stability._kernel", ["stability/_kernel.cpp"], cxx_std=17,
                                     extra_compile_args=["-O3"], depends=sorted(glob("stability/kernel/*.hpp")))])
