"""The compiled kernels are built wherever a C compiler is, and say which path runs."""

from __future__ import annotations

import os
import shutil
import sysconfig

import pytest

from priamos.sim.sonar import kernel as sonar_kernel
from priamos.sim.stepping import kernel as substep_kernel


def _compiler() -> str | None:
    cc = (sysconfig.get_config_var("CC") or "cc").split()[0]
    return shutil.which(cc)


@pytest.mark.skipif(_compiler() is None, reason="no C compiler: the numpy and rollout paths run")
def test_kernels_are_built_where_a_compiler_is() -> None:
    # setup.py builds them as optional extensions: a broken build installs silently, and
    # only this test says so.
    assert sonar_kernel._sonar_kernel is not None, sonar_kernel.status()
    assert substep_kernel._substep_kernel is not None, substep_kernel.status()
    if os.environ.get("PRIAMOS_SONAR_KERNEL", "1") != "0":
        assert sonar_kernel.status().startswith("compiled"), sonar_kernel.status()
    if os.environ.get("PRIAMOS_SUBSTEP_KERNEL", "1") != "0":
        assert substep_kernel.status().startswith("compiled"), substep_kernel.status()


def test_turning_a_kernel_off_is_said_and_undone() -> None:
    old = sonar_kernel.set_enabled(False)
    try:
        assert not sonar_kernel.enabled()
        assert sonar_kernel.status().startswith("numpy")
    finally:
        sonar_kernel.set_enabled(old)
    old = substep_kernel.set_enabled(False)
    try:
        assert not substep_kernel.available()
        assert substep_kernel.status().startswith("mujoco.rollout")
    finally:
        substep_kernel.set_enabled(old)
