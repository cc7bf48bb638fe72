"""Tests of sihd_ros.estimation."""
