"""sihd_ros: SIHD-2 velocity and acceleration estimation for the CRAFT winches."""
