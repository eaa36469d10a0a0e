"""The ROS 2 nodes: thin shells over :mod:`arm_selforg.core` and :mod:`arm_selforg.graph`
(one module per executable, the node class at module level).

``targets`` (moving objects), ``controller`` (the arm and its dissipation controller),
``metrics`` (Eq. (9) online), ``mock_arm_driver`` (a ros2_control-like velocity-controlled
arm), ``recorder`` and ``player`` (bags). Shared plumbing (parameters declared from the Spec
tables, descriptors, QoS, clocks, ``main``) is in :mod:`arm_selforg.nodes.base`.
"""
