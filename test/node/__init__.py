"""Tests of sihd_ros.node."""
