"""The ROS 2 entry points: the node and its command line, the player, the recorder, the demo."""
