"""vel_gripper_description: the gripper's URDF (xacro) from the model geometry, and RViz.

``render_urdf(description_params(model, opening_m, prefix))`` is the URDF text;
``python -m vel_gripper_description`` (``vel-gripper-urdf``) writes it. See the README.
"""

from vel_gripper_description.generate import (
    DescriptionParams,
    description_params,
    fold_angle_limits,
    load_model,
    render_urdf,
    xacro_path,
)

__all__ = [
    "DescriptionParams",
    "description_params",
    "fold_angle_limits",
    "load_model",
    "render_urdf",
    "xacro_path",
]
