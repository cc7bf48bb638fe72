"""The messages of the package: topic names, CDR layouts and the JointState decoder.

Used by the live node, the bag reader and the bag writer alike:

- :mod:`~sihd_ros.messages.names`: topic and message type names.
- :mod:`~sihd_ros.messages.cdr`: fixed CDR layouts of JointState and
  JointTrajectory, read and written with numpy, a message or a block at once.
- :mod:`~sihd_ros.messages.joint_states`: raw JointState to motor angles in
  the configured joint order.
- :mod:`~sihd_ros.messages.typestore`: rosbags' ROS 2 Jazzy type store, for
  the messages of no fixed layout (the node uses rclpy's instead).

Nothing is imported here: the node loads neither rosbags nor the type store.
"""

__all__ = ['cdr', 'joint_states', 'names', 'typestore']
