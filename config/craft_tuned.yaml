# Made by sihd_tune on 2026-12-18T14:01:49Z.
# Bags: bags/craft_sim; reference: truth; objective: velocity+acceleration; tuned: alpha, lambda_1, lambda_2, theta_1, theta_1b, lambda_3, lambda_4, theta_2.
# velocity: steady RMSE 0.03189 rad/s (eq. 32: 0.2902), smoothing ratio 401.2 (eq. 32: 1242)
# acceleration: steady RMSE 0.07454 rad/s² (eq. 32: 0.3861), smoothing ratio 1.613e+04 (eq. 32: 1301)
# Held out of the search: tuned 0.3315× eq. 32's error; written: the tuned set.
# estimator: sihd2, the default (--estimator sihd2): SIHD-2 is the package's reference; the tuned
#   Kalman filter is written beside it for comparison.
# Load with: sihd_node --ros-args --params-file tuned.yaml, or sihd_replay BAG --params tuned.yaml.
/**:
  ros__parameters:
    joint_names:
    - winch_1
    - winch_2
    - winch_3
    - winch_4
    - winch_5
    - winch_6
    - winch_7
    - winch_8
    gear_ratio: 8.0
    sample_period: 0.001
    max_gap: 0.05
    skip_stale: false
    estimator: sihd2
    alpha: 0.9835244534742905
    mu: 1.0
    lambda_1: 51.75467557314406
    lambda_2: 481.76327558176786
    theta_1: 0.9820995781757726
    theta_1b: 0.9926216720001934
    lambda_3: 132991.43106802116
    lambda_4: 481.65437751549393
    theta_2: 0.9926424743173897
    theta_2b: -1.0
    kalman:
      jerk_density: 0.05469889571503298
      angle_variance: 6.527574659983015e-08
