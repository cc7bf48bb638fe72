"""Tests of sihd_ros.estimator: the settings table, the registry, the joints' estimator."""
