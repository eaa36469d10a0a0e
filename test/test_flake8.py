"""Style: flake8 over the package, tests and benchmarks (configuration in setup.cfg)."""
import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.linter
def test_flake8():
    out = subprocess.run([sys.executable, '-m', 'flake8', 'arm_selforg', 'test', 'benchmarks',
                          'launch', 'scripts', 'setup.py'], cwd=REPO, capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stdout + out.stderr
