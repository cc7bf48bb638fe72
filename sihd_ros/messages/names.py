"""Node, topic and message type names, in one place for the node, the tools and the bags.

Nothing here imports anything: the command-line tools take their defaults
from it before they load numpy.
"""

from __future__ import annotations

__all__ = ['BACKWARD_DIFFERENCE_ESTIMATES', 'DIAGNOSTICS', 'DIOP_ESTIMATES', 'ESTIMATES',
           'GROUND_TRUTH', 'INPUT', 'JOINT_STATE', 'JOINT_STATES', 'JOINT_TRAJECTORY',
           'NODE_ESTIMATES', 'NODE_NAME', 'NODE_STATES', 'node_topic', 'PLATFORM_POSE',
           'POSE_STAMPED', 'STATES']

#: The node's default name (also the section of the parameter file named after it).
NODE_NAME = 'sihd_node'

JOINT_STATE = 'sensor_msgs/msg/JointState'
JOINT_TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'
POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'

#: The node's input, relative: its namespace and remapping apply.
INPUT = 'joint_states'
#: The node's outputs, in its private namespace (``~/``).
STATES = 'joint_states'
ESTIMATES = 'joint_estimates'
DIAGNOSTICS = '/diagnostics'


def node_topic(topic: str, node_name: str = NODE_NAME) -> str:
    """Return the absolute name of a node output (:data:`STATES`, :data:`ESTIMATES`)."""
    return f'/{node_name}/{topic}'


#: The node's outputs under its default name, as recorded and as sihd_replay writes them.
NODE_STATES = node_topic(STATES)
NODE_ESTIMATES = node_topic(ESTIMATES)
#: The offline references sihd_replay writes beside them.
DIOP_ESTIMATES = '/diop/joint_estimates'
BACKWARD_DIFFERENCE_ESTIMATES = '/backward_difference/joint_estimates'

#: The robot's JointState, where the tools read, play and simulate it by default.
JOINT_STATES = '/joint_states'
#: The exact values in simulated recordings (``sihd_sim`` writes them).
GROUND_TRUTH = '/craft/ground_truth'
#: The simulated platform pose.
PLATFORM_POSE = '/craft/platform_pose'
