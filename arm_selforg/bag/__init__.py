"""rosbag2-compatible MCAP bags without ROS: write, read, recover, message definitions.

See ../shared/ROSBAG2-MCAP.md for the layout contract and docs/CHOICES.md ("Bags") for the
choices made where it is silent.
"""
from .metadata import BagInfo, TopicInfo, qos_profile
from .msgdefs import UnknownMessageType, lookup
from .reader import BagError, BagMessage, BagReader, open_bag
from .writer import BagWriteError, BagWriter

__all__ = ['BagError', 'BagInfo', 'BagMessage', 'BagReader', 'BagWriteError', 'BagWriter',
           'TopicInfo', 'UnknownMessageType', 'lookup', 'open_bag', 'qos_profile']
