"""Tests of sihd_ros.bags."""
