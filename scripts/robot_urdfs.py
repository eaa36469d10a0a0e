"""Write urdf/robots/*.urdf: the kinematic URDFs of four robots from the example-robot-data wheel.

    pip download --no-deps example-robot-data==6.0.0 -d /tmp/erd
    python scripts/robot_urdfs.py /tmp/erd/example_robot_data-6.0.0-0-py3-none-any.whl

Each file keeps links, joints (origin, axis, limit, dynamics, mimic) and inertials; it drops
<visual>, <collision> (meshes), <material>, <gazebo>, <transmission> and <ros2_control>,
and starts with a comment naming its source file, the wheel's version and the licence."""
import io
import os
import sys
import xml.etree.ElementTree as ET
import zipfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from arm_selforg.graph.joints import MESH_URDFS  # noqa: E402

LICENCES = {    # upstream licence as the wheel's README for it states
    'ur5': 'BSD (ros-industrial/universal_robot)',
    'panda': 'Apache-2.0 (frankaemika/franka_ros)',
    'xarm7': 'BSD-3-Clause (xArm-Developer/xarm_ros2)',
    'so101': 'Apache-2.0 (TheRobotStudio/SO-ARM100)',
}
ROBOTS = {name: (MESH_URDFS[name], licence) for name, licence in LICENCES.items()}
PREFIX = 'cmeel.prefix/share/example-robot-data/robots/'
DROP = {'visual', 'collision', 'material', 'gazebo', 'transmission', 'ros2_control'}


def strip(root: ET.Element) -> None:
    """Remove the DROP elements anywhere below ``root``."""
    for parent in root.iter():
        for child in [c for c in parent if c.tag in DROP]:
            parent.remove(child)


def main(wheel: str, out: str) -> None:
    version = os.path.basename(wheel).split('-')[1]
    with zipfile.ZipFile(wheel) as zf:
        for name, (member, licence) in ROBOTS.items():
            root = ET.parse(io.BytesIO(zf.read(PREFIX + member))).getroot()
            strip(root)
            ET.indent(root, space='  ')
            header = (f'<?xml version="1.0"?>\n<!-- {name}: {member} of the example-robot-data '
                      f'wheel {version} (PyPI), licence {licence}: see LICENSE beside this '
                      f'file. Kinematics, limits, dynamics and inertials only: '
                      f'{", ".join(sorted(DROP))} removed by scripts/robot_urdfs.py. -->\n')
            with open(os.path.join(out, name + '.urdf'), 'w', encoding='utf-8') as fh:
                fh.write(header + ET.tostring(root, encoding='unicode') + '\n')


if __name__ == '__main__':
    main(sys.argv[1], os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                   'urdf', 'robots'))
