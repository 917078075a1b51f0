# docker compose -f docker/compose.yaml up driver sim       # the gripper, one node per container
# docker compose -f docker/compose.yaml run --rm test       # the integration tests
x-ros: &ros
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: vel_gripper:latest
  environment:
    ROS_DOMAIN_ID: "${ROS_DOMAIN_ID:-42}"
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
    # Shared memory does not cross containers; use UDP so discovery and data both work.
    FASTDDS_BUILTIN_TRANSPORTS: UDPv4
  networks: [ros]

services:
  driver:
    <<: *ros
    command: >-
      ros2 run vel_gripper_driver driver --ros-args -r __ns:=/vel_gripper
      --params-file /ws/install/vel_gripper_driver/share/vel_gripper_driver/config/driver.yaml
      -p backend:=mock
    stop_signal: SIGINT
  sim:
    <<: *ros
    command: ros2 run vel_gripper_sim sim --ros-args -r __ns:=/vel_gripper
    stop_signal: SIGINT
    depends_on: [driver]
  test:
    <<: *ros
    # The integration tests start their own node processes inside this container.
    environment:
      ROS_DOMAIN_ID: "43"
      ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
    # Not the live view's browser test: Ubuntu (the ROS image) has no Chromium deb, only a
    # snap; it runs in `make test` on Debian, where tools/browser.sh installs Chromium.
    command: >-
      python3 -m pytest -q tests/integration
      --deselect tests/integration/test_live.py::test_in_a_real_browser_the_page_draws_the_gripper_live
    profiles: [test]

networks:
  ros: {}
