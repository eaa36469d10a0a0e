"""The graph's contract, ROS-free: topic names and the joint mapping (``topics``), the
internals row (``internals``), the Eq. (9) monitor (``monitor``), real-time pacing and the
lockstep queue (``pacing``), input checks (``inputs``), and who declares which parameter
(``parameters``). The nodes (``arm_selforg.nodes``) are thin ROS shells around it and the core.
"""
