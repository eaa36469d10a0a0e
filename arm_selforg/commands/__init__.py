"""The ``arm_selforg`` commands, one module each (``cli.COMMANDS``); what several share."""


def add_chain_arguments(p) -> None:
    """The options that pick a serial chain out of a URDF (``ros2-control``,
    ``robot-preset``)."""
    p.add_argument('--urdf', required=True, metavar='URDF',
                   help="the robot: a URDF file, or one of the package's robots (ur5, panda, "
                        'xarm7, so101)')
    p.add_argument('--base-link', default='', help='first link of the chain (default: the root)')
    p.add_argument('--tip-link', default='',
                   help='last link of the chain, the hand (default: the end of the only chain)')
