# The gripper bring-up: `vel-gripper launch` (or python -m vel_gripper_bringup.launcher)
# and `ros2 launch vel_gripper_bringup gripper.launch.py` start these nodes (driver, sim,
# controller) as separate processes. Paths are relative to this file, or
# $(find-pkg-share PKG)/... as in ROS launch.
namespace: /vel_gripper
ros_domain_id: null      # null: inherit ROS_DOMAIN_ID from the environment
ready_timeout_s: 30.0
# The gripper itself, stated once: every node that declares one of these parameters gets
# it (driver: all three; sim: tip_free_folds; controller: tip_free_folds and
# max_pressure_kpa). --set gripper.tip_free_folds=4 changes it for all of them. The sim and
# the controller take the fold count from the finger model (10 folds).
gripper:
  n_folds: 10               # folds per finger
  tip_free_folds: 3         # the tip preset (set_tip_mode true); the paper's: 3 free
  max_pressure_kpa: 130.0   # the cap: the paper's tested range
# Several grippers on one domain: `vel-gripper launch --gripper left_hand --gripper
# right_hand` (ros2 launch: gripper:="left_hand right_hand"), or a `grippers:` list. Each
# runs the nodes below in its own namespace (default /<name><namespace>, e.g.
# /left_hand/vel_gripper), its TF frames under its frame_prefix (default <name>_), its
# sim's clock on <namespace>/clock; `parameters` override a node's for that gripper only.
# grippers:
#   - name: left_hand
#     parameters:
#       sim: {palm_xyz_m: [0.0, 0.15, 0.0]}
#   - name: right_hand
#     namespace: /right_hand/vel_gripper
#     frame_prefix: right_hand_
#     parameters:
#       sim: {palm_xyz_m: [0.0, -0.15, 0.0]}
#     disable: [controller]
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
      lifecycle: active      # a managed node (unconfigured with --autostart false)
  sim:
    module: vel_gripper_sim
    executable: sim
    parameters:
      object: none           # a preset (plate_22g, block_202g, spray_bottle_435g, ...) or YAML
      opening_m: 0.06        # gap between the finger faces
      gravity_m_s2: 9.81     # 0 for the paper's horizontal bending test
      real_time_factor: 1.0
    ready:
      services: [reset]
      topics: [joint_states]
      first_message: joint_states
      heard_from: {driver: pressure_readings}  # the driver's pressure reaches the sim
  controller:
    module: vel_gripper_controller
    executable: controller
    parameters:
      goal_tolerance_rad: 0.02           # reached_goal within this tip angle
      stall_velocity_threshold_rad_s: 0.02
      stall_timeout_s: 1.0               # not moving this long short of the goal: stalled
      control_rate_hz: 50.0
      feedback_rate_hz: 10.0
    ready:
      actions: [gripper_cmd, parallel_gripper_cmd, grasp]
      topics: [estimated_joint_states]
  live:                      # the live view (vel_gripper_live): `vel-gripper launch --live`
    module: vel_gripper_live
    executable: live
    enabled: false           # --live (ros2 launch: live:=true) starts it
    parameters:
      host: 127.0.0.1        # this machine only; another host exposes it, unauthenticated
      port: 8780             # the page: http://localhost:8780/
      ws_port: 8765          # the Foxglove WebSocket (the Foxglove app's default port)
      frame_rate_hz: 50.0    # frames to the page at most; 100 Hz joint states coalesced
