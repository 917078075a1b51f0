"""The sim's lab: the paper's experiments, its findings and their figures.

Each experiment is a function returning a JSON-safe dict and has a chart; the CLI
(:mod:`vel_gripper_sim.lab.cli`)::

    python -m vel_gripper_sim.lab bending --out out/
    python -m vel_gripper_sim.lab all --out out/

writes ``out/sim_<name>.json`` and ``out/sim_<name>.png``. The lab builds on the runtime
(:mod:`vel_gripper_sim.world`, :mod:`vel_gripper_sim.scenes`), which never imports it;
matplotlib is imported in :mod:`vel_gripper_sim.lab.plots` only. All results are
*simulation* results of the placeholder finger model, not measurements.
"""
