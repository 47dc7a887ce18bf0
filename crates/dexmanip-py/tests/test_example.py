"""The notebook-style example of examples/python runs and says what it did."""

import re
import subprocess
import sys

from conftest import ROOT


def test_the_python_example_learns_and_writes():
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "python" / "learn_and_write.py")],
        check=True,
        capture_output=True,
        text=True,
        timeout=600,
    ).stdout
    assert "collected 5800 pairs" in out, out
    r2 = float(re.search(r"3-fold R2 of the inverse map: ([0-9.]+)", out).group(1))
    assert r2 > 0.9, out
    assert "native hand: reached" in out and "Python hand: reached" in out, out
    assert "letter C: reached True" in out, out
