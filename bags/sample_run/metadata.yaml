rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 299979517318
  files:
  - duration:
      nanoseconds: 299979517318
    message_count: 22430
    path: sample_run.mcap
    starting_time:
      nanoseconds_since_epoch: 1748849400000303839
  message_count: 22430
  relative_file_paths:
  - sample_run.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1748849400000303839
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 15000
    topic_metadata:
      name: /speed
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 5930
    topic_metadata:
      name: /braking
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 1500
    topic_metadata:
      name: /axle_load
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  version: 9
