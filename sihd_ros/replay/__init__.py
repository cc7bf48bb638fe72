"""Offline replay of bags with the paper's comparison (``sihd_replay``)."""
