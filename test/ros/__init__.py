"""Tests of the ROS entry points (sihd_ros.ros): the node, its signals and arguments, player."""
