"""Issue 23 (trust every number and input, round 2), the parts without ROS: degenerate values
inside the declared ranges, outputs that cannot be written, a parameter set twice in a file,
and the small things of the metrics summary and the node help."""
import os
import subprocess
import sys

import pytest

from arm_selforg.core.config import read_parameter_file
from arm_selforg.core.params import ParameterError

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cli(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, '-m', 'arm_selforg', *args], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout)


# --- item 3: one parameter set twice in a file --------------------------------------------
def test_a_parameter_file_setting_one_name_twice_is_refused_with_both_lines(tmp_path):
    path = tmp_path / 'twice.yaml'
    path.write_text('/**:\n  ros__parameters:\n    U_m: 17.0\n    dt: 0.01\n    U_m: 20.0\n')
    with pytest.raises(ParameterError, match=r"'U_m' is set twice \(lines 3 and 5\)"):
        read_parameter_file(str(path))
    r = cli('simulate', '--config', str(path), '--steps', '10')
    assert r.returncode == 2
    assert r.stderr.strip().count('\n') == 0 and 'lines 3 and 5' in r.stderr
    # two node blocks may set one name (the '/**' block first): that is merging, not a repeat
    path.write_text('/**:\n  ros__parameters:\n    U_m: 17.0\ncontroller:\n'
                    '  ros__parameters:\n    U_m: 20.0\n')
    assert read_parameter_file(str(path))['U_m'] == 20.0
