# The gripper bring-up: `vel-gripper launch` (or python -m vel_gripper_bringup.launcher)
# and `ros2 launch vel_gripper_bringup gripper.launch.py` start these nodes as separate
# processes. Paths are relative to this file, or $(find-pkg-share PKG)/... as in ROS launch.
namespace: /vel_gripper
ros_domain_id: null      # null: inherit ROS_DOMAIN_ID from the environment
ready_timeout_s: 30.0
nodes:
  driver:
    module: vel_gripper_driver   # python -m MODULE; also the ROS package
    executable: driver           # the ros2 run / ros2 launch executable
    params_file: $(find-pkg-share vel_gripper_driver)/config/driver.yaml
    parameters:
      backend: mock
    ready:
      services: [set_tip_mode, vent, home_tendon, recover]
      topics: [pressure, mode]
  sim:
    module: vel_gripper_sim
    executable: sim
    parameters:
      object: none           # a preset (plate_22g, block_202g, spray_bottle_435g, ...) or YAML
      opening_m: 0.06        # gap between the finger faces
      gravity_m_s2: 9.81     # 0 for the paper's horizontal bending test
      tip_free_folds: 3      # must match the driver's
      real_time_factor: 1.0
    ready:
      services: [reset]
      topics: [joint_states]
      first_message: joint_states
