"""Shared fixtures: the `dexmanip` command line (for the cross-checks against the CLI's files)."""

import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


def dexmanip_bin():
    """The `dexmanip` binary: $DEXMANIP_BIN, else the workspace's debug or release build."""
    env = os.environ.get("DEXMANIP_BIN")
    if env:
        return env
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    for profile in ("debug", "release"):
        exe = target / profile / "dexmanip"
        if exe.exists():
            return str(exe)
    return shutil.which("dexmanip")


@pytest.fixture(scope="session")
def cli():
    exe = dexmanip_bin()
    if exe is None:
        # CI builds the binary before pytest runs (.ci/run sets DEXMANIP_BIN): there this fails.
        if os.environ.get("CI"):
            pytest.fail("the dexmanip binary is not built (set DEXMANIP_BIN)")
        pytest.skip("the dexmanip binary is not built (cargo build; or set DEXMANIP_BIN)")
    return exe
