"""Tests of sihd_ros.messages."""
