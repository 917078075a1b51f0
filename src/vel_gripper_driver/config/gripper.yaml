# The gripper bring-up: `vel-gripper launch` (or python -m vel_gripper_driver.launcher)
# starts these nodes as separate processes. Paths are relative to this file.
namespace: /vel_gripper
ros_domain_id: null      # null: inherit ROS_DOMAIN_ID from the environment
ready_timeout_s: 30.0
nodes:
  driver:
    module: vel_gripper_driver   # python -m MODULE; also the ROS package
    executable: driver           # the ros2 run / ros2 launch executable
    params_file: driver.yaml
    parameters:
      backend: sim
    ready:
      services: [set_tip_mode, vent, home_tendon, recover]
      topics: [pressure, mode]
  sim:
    module: vel_gripper_sim
    executable: sim
    parameters: {}
    ready:
      services: [reset]
      topics: [joint_states]
      first_message: joint_states
