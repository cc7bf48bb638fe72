"""Tests of sihd_ros.replay."""
