"""The ROS 2 nodes: thin shells over :mod:`arm_selforg.core` (one module per executable).

``targets`` (moving objects), ``controller`` (the arm and its dissipation controller),
``metrics`` (Eq. (9) online) and ``mock_arm_driver`` (a ros2_control-like velocity-controlled
arm). Shared plumbing (parameter descriptors from the parameter tables, validation, QoS,
clocks, ``main``) is in :mod:`arm_selforg.nodes.common`; the nodes' own parameters are in
:mod:`arm_selforg.nodes.specs`.
"""
