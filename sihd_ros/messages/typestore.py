"""The one rosbags type store of the package: ROS 2 Jazzy.

It (de)serialises the messages of no fixed layout when bags are read or
written and gives their schemas; the node uses rclpy's own message types.
"""

from __future__ import annotations

from rosbags.typesys import get_typestore, Stores

__all__ = ['TYPESTORE']

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
