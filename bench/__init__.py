"""Benchmarks of sihd_ros: ``python -m bench`` (``make bench``) prints the figures."""
