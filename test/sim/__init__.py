"""Tests of sihd_ros.sim."""
