"""CRAFT recording simulator with exact ground truth (``sihd_sim``)."""
