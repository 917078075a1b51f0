"""The pull-out curve of one object and one lock (``python -m vel_gripper_sim.lab
pullout-curve``): its rows, its refusals and its picture."""

import json

import matplotlib.image as mpimg
import pytest

from vel_gripper_sim.lab.cli import main
from vel_gripper_sim.lab.common import default_model
from vel_gripper_sim.lab.pull_out_curve import pull_out_curve

MODEL = default_model()


@pytest.mark.parametrize(
    ("obj", "locked", "pressures", "words"),
    [
        ("none", 0, (40.0,), "a pull-out needs an object"),
        ("block_202g", 10, (40.0,), "locked_folds 10 must be in [0, 9] for 10 folds"),
        ("block_202g", 0, (200.0,), "must be in (0, 130] kPa"),
        ("block_202g", 0, (), "must be in (0, 130] kPa"),
    ],
)
def test_bad_requests_are_refused_naming_the_value_and_the_limit(obj, locked, pressures, words):
    with pytest.raises(ValueError) as err:
        pull_out_curve(MODEL, obj, locked, pressures)
    assert words in str(err.value)


def test_the_cli_writes_the_curve_and_its_picture(tmp_path):
    """The 40 mm cylinder in full mode at two pressures: the force rises with pressure."""
    argv = ["pullout-curve", "--object", "cylinder_40mm", "--locked", "0"]
    assert main([*argv, "--pressures", "40,100", "--out", str(tmp_path)]) == 0
    result = json.loads((tmp_path / "sim_pullout-curve.json").read_text())
    assert (result["object"], result["locked_folds"], result["free_folds"]) == (
        "cylinder_40mm",
        0,
        10,
    )
    low, high = (r["pull_out_n"] for r in result["rows"])
    assert low is not None and 0.0 < low < (high if high is not None else 1e9)
    assert mpimg.imread(tmp_path / "sim_pullout-curve.png").std() > 0.01
