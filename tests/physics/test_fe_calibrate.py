"""vel_gripper_fe.calibrate: geometry YAML -> FE curves -> fitted model and fold law."""

from __future__ import annotations

import json
import re

import pytest
import yaml

from vel_gripper_fe.calibrate import main
from vel_gripper_model.calibration import load_calibration

#: FE tests take 5-60 s on a quiet machine and a few times that on a loaded one: more
#: than the suite's 120 s default, so that a busy CI machine cannot fail them.
FE_TIMEOUT_S = 600


def _yaml(tmp_path, doc):
    path = tmp_path / "finger.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(
    ("doc", "extra", "match"),
    [
        ({"n_folds": 2, "wall": 1e-3}, [], "unknown geometry fields"),
        ({"n_folds": 2, "t_w": -1e-3}, [], "t_w"),
        ([1, 2], [], "mapping"),
        ({"n_folds": 2}, ["--locked", "2"], r"0\.\.1"),
        ({"n_folds": 2}, ["--pressures-kpa", "10,nan"], "outside"),
        ({"n_folds": 2}, ["--pressures-kpa", "20,10"], "increasing"),
        ({"n_folds": 2}, ["--wall-elements", "0"], "wall_elements"),
    ],
)
def test_bad_input_exits_2_naming_the_value(tmp_path, capsys, doc, extra, match):
    assert main([str(_yaml(tmp_path, doc)), "--out", str(tmp_path / "o"), *extra]) == 2
    err = capsys.readouterr().err
    assert re.search(match, err), err


@pytest.mark.timeout(FE_TIMEOUT_S)
def test_one_command_from_yaml_to_calibration_and_fold_law(tmp_path, capsys):
    path = _yaml(tmp_path, {"n_folds": 1, "t_w": 1.0e-3})
    out = tmp_path / "out"
    argv = [str(path), "--out", str(out), "--pressures-kpa", "10,20", "--element-size-mm", "4"]
    argv += ["--wall-elements", "1", "--fit", "alpha", "--cache", str(tmp_path / "c"), "--quiet"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "max error" in text and "RMS" in text
    cal = load_calibration(out / "calibration.yaml")
    assert cal.geometry.n_folds == 1 and cal.geometry.t_w == 1.0e-3
    assert cal.n_points == 2 and cal.max_error_pct < 10.0
    fe = json.loads((out / "fe_curves.json").read_text())["cases"][0]
    model = cal.model()
    for p, theta in zip(fe["pressures_pa"], fe["tip_angle_rad"], strict=True):
        assert abs(model.angle(p) - theta) / theta < 0.1
    law = yaml.safe_load((out / "fold_law.yaml").read_text())
    assert law["pressure_pa"][-1] == 20e3
    assert law["fold_angle_eq_rad"][-1] == pytest.approx(model.fold_angle(20e3))
    # A rerun solves nothing: every FE curve comes from the cache.
    assert main(argv) == 0
    assert "0 FE solves, 1 from the cache" in capsys.readouterr().out
