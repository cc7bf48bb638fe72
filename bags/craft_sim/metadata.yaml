rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 90000000000
  files:
  - duration:
      nanoseconds: 90000000000
    message_count: 117003
    path: craft_sim.mcap
    starting_time:
      nanoseconds_since_epoch: 1733000000000000000
  message_count: 117003
  relative_file_paths:
  - craft_sim.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1733000000000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 90001
    topic_metadata:
      name: /joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 18001
    topic_metadata:
      name: /craft/ground_truth
      offered_qos_profiles: []
      serialization_format: cdr
      type: trajectory_msgs/msg/JointTrajectory
      type_description_hash: 
        RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e
  - message_count: 9001
    topic_metadata:
      name: /craft/platform_pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  version: 9
