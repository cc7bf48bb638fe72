"""CRAFT recording simulator with exact ground truth (``sihd_sim``)."""

__all__ = ['cli', 'measurement', 'model', 'recording', 'scenarios', 'trajectory']
