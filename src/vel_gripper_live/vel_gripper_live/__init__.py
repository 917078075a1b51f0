"""The gripper live, in a browser and in the Foxglove app: ``vel-gripper live``.

:mod:`~vel_gripper_live.scene` (the pure core: what the page draws),
:mod:`~vel_gripper_live.inputs` (messages to plain values), :mod:`~vel_gripper_live.web`
(the page's HTTP server), :mod:`~vel_gripper_live.node` (the node), and
:mod:`~vel_gripper_live.protocol` (a Foxglove WebSocket client, for tests and benchmarks).
"""
