# vel_gripper on a full ROS 2 Jazzy install: colcon build, then ros2 launch.
# Build from the repository root:  docker build -f docker/Dockerfile -t vel_gripper .
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    PYTHONUNBUFFERED=1

# Runtime and test dependencies from Debian/ROS packages; pymunk and yourdfpy (the URDF
# test's parser) are not packaged, so pip. control_msgs and tf2_msgs are the distribution's
# (never the venv-only subsets under interfaces/); the rosidl generators build
# src/vel_gripper_interfaces; xacro renders the URDF that robot_state_publisher serves.
# RViz (rviz:=true) is not installed: it needs a display. The AVR toolchain and simavr
# build firmware/ (the VELG firmware and its simulated board, which the serial tests use).
# The live view (vel_gripper_live): foxglove-sdk and websockets (>= 13 for its asyncio
# API; noble's python3-websockets is 10.4) from pip. Its browser test needs Debian's
# Chromium, which Ubuntu ships only as a snap: the compose test service leaves it out.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
        python3-pip python3-numpy python3-scipy python3-yaml python3-serial \
        python3-matplotlib python3-pytest python3-hypothesis python3-colcon-common-extensions \
        ros-jazzy-diagnostic-msgs ros-jazzy-visualization-msgs ros-jazzy-std-srvs \
        ros-jazzy-rosgraph-msgs ros-jazzy-control-msgs ros-jazzy-action-msgs \
        ros-jazzy-rosidl-default-generators ros-jazzy-rosidl-default-runtime \
        ros-jazzy-tf2-msgs ros-jazzy-xacro ros-jazzy-robot-state-publisher \
        make gcc-avr avr-libc libsimavr-dev libelf-dev pkg-config \
    && rm -rf /var/lib/apt/lists/* \
    && pip3 install --no-cache-dir --break-system-packages pymunk==7.4.0 pytest-timeout==2.4.0 \
        yourdfpy==0.0.60 foxglove-sdk==0.30.3 websockets==17.4

WORKDIR /ws
COPY src/ src/
# ament_python packages and the rosidl package vel_gripper_interfaces (ament_cmake).
RUN . /opt/ros/jazzy/setup.bash \
    && colcon build --event-handlers console_direct- --cmake-args -DBUILD_TESTING=OFF \
    && rm -rf build log

# The firmware ELF and the simulated board; SimBoard finds them through VELG_FIRMWARE_DIR
# (the installed packages are not the repository).
COPY firmware/ firmware/
RUN make -C firmware PYTHON=python3 \
    && rm -f firmware/build/*.tmp
ENV VELG_FIRMWARE_DIR=/ws/firmware

# Tests run from the image too (the compose `test` service).
COPY tests/ tests/
COPY pyproject.toml ./
COPY docker/entrypoint.sh /entrypoint.sh

ENV ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "vel_gripper_bringup", "gripper.launch.py"]
