# Driver parameters: python -m vel_gripper_driver --ros-args --params-file config/driver.yaml
# (installed to share/vel_gripper_driver/config/driver.yaml).
/**/driver:
  ros__parameters:
    autostart: true           # configure + activate at start-up; false: unconfigured
    backend: mock             # mock | serial (old name sim: deprecated)
    serial_port: /dev/ttyACM0 # the VELG controller (or an emulator's --link path)
    # The bring-up (vel-gripper launch, ros2 launch) passes these three from the
    # gripper: block of vel_gripper_bringup/config/gripper.yaml, over this file.
    max_pressure_kpa: 130.0   # hard cap, read-only
    n_folds: 10
    tip_free_folds: 3         # the tip preset: the paper locks at the third-last fold
    publish_rate_hz: 50.0
    status_rate_hz: 10.0      # status topic, steady rate (and on every change)
    control_rate_hz: 100.0
    setpoint_timeout_s: 0.5   # pressure_setpoint watchdog; 0 disables
    tracking_timeout_s: 1.5
    motion_timeout_s: 5.0
    mock_faults: none         # fault injection (mock only)
    lock:
      steps_per_mm: 80.0
      travel_per_fold_mm: 6.0 # tendon travel per locked fold
    mock:
      tau_s: 0.15
      slew_kpa_per_s: 600.0
      supply_kpa: 200.0
      noise_kpa: 0.2
      seed: 0
      speed_mm_per_s: 60.0
      homing_speed_mm_per_s: 30.0
      engage_time_s: 0.15
    serial:
      baudrate: 115200
      reply_timeout_s: 0.1
      retries: 2
      reconnect_interval_s: 0.5
