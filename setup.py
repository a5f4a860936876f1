"""Build step of the one C extension, mapcal.nav._native (everything else is in pyproject.toml).

The extension is optional: without a C compiler the install still succeeds and
the route planner uses its numba kernels instead (README "Performance").
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension("mapcal.nav._native", ["nav/_native.c"], optional=True,
                             extra_compile_args=["-O2", "-ffp-contract=off"])])
