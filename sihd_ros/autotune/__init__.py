"""Auto-tuning while the node runs: collect the input, tune beside the live path, decide.

Nothing here imports ROS: :mod:`~sihd_ros.autotune.window` keeps the latest
input, :mod:`~sihd_ros.autotune.machine` is the collect → tune → decide →
apply state machine, :mod:`~sihd_ros.autotune.job` the tuning process.
"""
