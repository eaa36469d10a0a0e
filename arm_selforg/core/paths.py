"""Where the package's data lives: the ``config/`` folder (model.yaml, the variants' presets)."""
from __future__ import annotations

import os
import sys


def config_dir() -> str:
    """The folder of model.yaml and the presets: the source tree's ``config/`` or an installed
    ``share/arm_selforg/config`` (the package's prefix, then AMENT_PREFIX_PATH)."""
    here = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))), 'config')
    candidates = [here, os.path.join(sys.prefix, 'share', 'arm_selforg', 'config')]
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidates.append(os.path.join(prefix, 'share', 'arm_selforg', 'config'))
    for path in candidates:
        if os.path.isfile(os.path.join(path, 'model.yaml')):
            return path
    raise FileNotFoundError('no arm_selforg config folder (model.yaml) found; looked in ' +
                            ', '.join(candidates))


def model_file() -> str:
    """``config/model.yaml``: the values every variant shares."""
    return os.path.join(config_dir(), 'model.yaml')


def builtin_preset(label: str) -> str:
    """``config/<label>.yaml``: the preset of a built-in variant (``label`` its NAME)."""
    return os.path.join(config_dir(), label.lower() + '.yaml')


def urdf_file() -> str:
    """``urdf/arm.urdf`` beside the config folder (source tree or installed share folder)."""
    return os.path.join(os.path.dirname(config_dir()), 'urdf', 'arm.urdf')


def robot_urdf(name: str) -> str:
    """``urdf/robots/<name>.urdf``, a robot's kinematic URDF (ur5, panda, xarm7, so101)."""
    folder = os.path.join(os.path.dirname(urdf_file()), 'robots')
    path = os.path.join(folder, name + '.urdf')
    if not os.path.isfile(path):
        known = sorted(f[:-5] for f in os.listdir(folder) if f.endswith('.urdf')) \
            if os.path.isdir(folder) else []
        raise FileNotFoundError(f'robot {name!r}: no {path} (robots: {", ".join(known)})')
    return path


def robot_preset(name: str) -> str:
    """``config/<name>.yaml``: a robot's preset (ur5, panda, xarm7, so101; arm: chain)."""
    path = os.path.join(config_dir(), name + '.yaml')
    if not os.path.isfile(path):
        raise FileNotFoundError(f'robot {name!r}: no preset {path}')
    return path
