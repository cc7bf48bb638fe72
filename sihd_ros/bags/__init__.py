"""Bag input and output: reading (rosbag2, MCAP, ROS 1, damaged MCAP), joint selection, writing.

The messages themselves (CDR layouts, the JointState decoder, the type store)
are :mod:`sihd_ros.messages`.
"""

__all__ = ['mcap_reader', 'mcap_writer', 'reader', 'recovery', 'selection', 'writer']
