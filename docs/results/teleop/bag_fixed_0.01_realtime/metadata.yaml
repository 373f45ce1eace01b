rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 11800000000
  files:
  - duration:
      nanoseconds: 11800000000
    message_count: 4842
    path: bag_fixed_0.01_realtime.new.mcap
    starting_time:
      nanoseconds_since_epoch: 940000000
  message_count: 4842
  relative_file_paths:
  - bag_fixed_0.01_realtime.new.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 940000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 963
    topic_metadata:
      name: /reference/motion
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 500
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: top_msgs/msg/MotionFrame
      type_description_hash: 
        RIHS01_69c02fa095ef574d1716f8981f7facee9905f1ed5bfb26279423807333a7f505
  - message_count: 523
    topic_metadata:
      name: /top/target
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 500
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: top_msgs/msg/MotionTarget
      type_description_hash: 
        RIHS01_2570c61a22fca8c2687aec67a9901930b1fdd23f35fc329bd80779d5df899a80
  - message_count: 593
    topic_metadata:
      name: /sim/status
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 500
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: top_msgs/msg/SimStatus
      type_description_hash: 
        RIHS01_e5fd09f1b11442456426c601c79bac7515ec86be2c23c44a1d082228537df199
  - message_count: 593
    topic_metadata:
      name: /sim/stability
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 500
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: top_msgs/msg/StabilityState
      type_description_hash: 
        RIHS01_c300ec6d89b99b4c5bff8a2fd85f274219a23d1562ff68de2c90b0f98f3d5f40
  - message_count: 593
    topic_metadata:
      name: /joint_states
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 500
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 1
    topic_metadata:
      name: /robot_description
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  - message_count: 593
    topic_metadata:
      name: /tf
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 500
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: tf2_msgs/msg/TFMessage
      type_description_hash: 
        RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087
  - message_count: 20
    topic_metadata:
      name: /teleop/status
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 500
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: top_msgs/msg/NodeStatus
      type_description_hash: 
        RIHS01_3d8311bd0c8cc29c0b0c9fe15842fb75e0ae1d2c5d10af0d07f476e5a83151be
  - message_count: 963
    topic_metadata:
      name: /teleop/human_pose
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 500
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: top_msgs/msg/HumanPose
      type_description_hash: 
        RIHS01_75fb079867e803bd69e0442d133ac8fff4d32e3d87040f862dfe9c631511a90a
  version: 9
