"""The compiled parts of the package: the sonar scan (priamos/sim/sonar/kernel.py) and a
period's sub-steps (priamos/sim/stepping/kernel.py).

Everything else is in pyproject.toml. Both are optional at build time: without a C compiler
the package installs, the sonar takes its numpy path and the suite MuJoCo's rollout, which
give the same results, slower (`priamos bench` says which ran).
"""

import sys

from setuptools import Extension, setup

# The kernel must do numpy's arithmetic bit for bit: no contracted multiply-adds, no fast math.
_STRICT_MATH = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off", "-fno-fast-math"]


def _kernel(package: str) -> Extension:
    return Extension(
        f"priamos.sim.{package}._kernel",
        sources=[f"priamos/sim/{package}/_kernel.c"],
        extra_compile_args=_STRICT_MATH,
        libraries=[] if sys.platform == "win32" else ["m"],
        optional=True,
    )


setup(ext_modules=[_kernel("sonar"), _kernel("stepping")])
