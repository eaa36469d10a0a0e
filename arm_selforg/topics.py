"""Names shared by the nodes, the recorder and the analysers: topics, frames, joints, fields.

Joint angles: the paper's alpha is the shoulder angle; its beta is the angle between the
forearm and the upper arm's extension such that beta = pi is a straight arm. With the usual
serial-chain convention (hand = l1 e(q1) + l2 e(q1 + q2)) this is

    shoulder_joint = alpha,            elbow_joint = pi - beta
    shoulder velocity = d alpha / dt,  elbow velocity = - d beta / dt

(see :func:`joint_positions_from_angles`).
"""
from __future__ import annotations

import math

BASE_FRAME = 'base_link'
JOINT_NAMES = ('shoulder_joint', 'elbow_joint')

TOPIC_TARGETS = 'targets'                  # geometry_msgs/PoseArray, BASE_FRAME
TOPIC_TARGET_MARKERS = 'targets/markers'   # visualization_msgs/MarkerArray
TOPIC_JOINT_STATES = 'joint_states'        # sensor_msgs/JointState
TOPIC_HAND = 'hand'                        # geometry_msgs/PointStamped, BASE_FRAME
TOPIC_INTERNALS = 'controller/internals'   # std_msgs/Float64MultiArray, INTERNALS_FIELDS
TOPIC_COMMANDS = 'forward_velocity_controller/commands'  # std_msgs/Float64MultiArray
TOPIC_CLOCK = '/clock'

INTERNALS_FIELDS = ('t', 'step', 'U', 'f', 'v_arm', 'd0', 'd1', 'nearest')
"""Order of ``controller/internals`` data: time (s), step index, potential U (J), dissipation
f (1/s), hand speed |v_arm| (m/s), the variant's state d0, d1 (see core.model), the index of
the object nearest to the hand; then R_i (m) for each object. The array's
``layout.dim[0].label`` lists the same names, comma separated, so plots are labelled."""


def joint_positions_from_angles(alpha: float, beta: float) -> tuple[float, float]:
    """(shoulder_joint, elbow_joint) in rad from the paper's (alpha, beta)."""
    return alpha, math.pi - beta


def angles_from_joint_positions(shoulder: float, elbow: float) -> tuple[float, float]:
    """The paper's (alpha, beta) in rad from (shoulder_joint, elbow_joint)."""
    return shoulder, math.pi - elbow
