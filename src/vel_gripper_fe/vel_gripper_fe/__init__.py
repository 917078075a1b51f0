"""vel_gripper_fe: a finite-element twin of one fold finger (felupe, no ROS).

SI units at the API (m, Pa, rad); mm and MPa inside. Quick start::

    from dataclasses import replace
    from vel_gripper_model import FingerGeometry
    from vel_gripper_fe import MeshOptions, solve_bending
    r = solve_bending(replace(FingerGeometry(), n_folds=2), [20e3], locked_folds=0)
    r.tip_angle_rad, r.fold_angles_rad, r.min_gap_m, r.converged
"""
