"""ament_python package arm_selforg: self-organized task switching of a robot arm."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'arm_selforg'

TEST_REQUIRES = ['pytest>=8', 'pytest-timeout>=2.3', 'pytest-xdist>=3.5', 'psutil>=5.9',
                 'flake8>=7', 'rosbags>=0.10', 'catkin-pkg>=1.0', 'colcon-common-extensions>=0.3']
"""`pip install -e .[test]`: the test tools, as in requirements.txt (test_dependencies.py)."""

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'benchmarks']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/foxglove', glob('config/foxglove/*.json')),
        ('share/' + package_name + '/config/plotjuggler', glob('config/plotjuggler/*.xml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
        ('share/' + package_name + '/urdf/robots', glob('urdf/robots/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='arm_selforg developers',
    maintainer_email='arm-selforg@example.org',
    description='Self-organized target switching of a simulated 2-joint arm as ROS 2 nodes',
    license='Apache-2.0',
    extras_require={'test': TEST_REQUIRES},
    entry_points={
        'console_scripts': [
            'arm_selforg = arm_selforg.cli:main',
            'recorder = arm_selforg.nodes.recorder:main',
            'player = arm_selforg.nodes.player:main',
            'targets = arm_selforg.nodes.targets:main',
            'controller = arm_selforg.nodes.controller:main',
            'metrics = arm_selforg.nodes.metrics:main',
            'mock_arm_driver = arm_selforg.nodes.mock_arm_driver:main',
            'mujoco_arm_driver = arm_selforg.nodes.mujoco_arm_driver:main',
        ],
    },
)
