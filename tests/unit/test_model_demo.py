"""The model demo prints the full/tip table and writes its chart."""

import math
import sys

from vel_gripper_model import FingerModel
from vel_gripper_model.demo import main, table


def test_table_lists_the_paper_pressures_in_both_modes():
    model = FingerModel()
    rows = table(model).splitlines()
    assert len(rows) == 1 + 14  # header + 0..130 kPa in 10 kPa steps
    last = rows[-1].split()
    assert float(last[0]) == 130
    assert float(last[2]) == round(math.degrees(model.angle(130e3)), 2)
    assert float(last[3]) == round(math.degrees(model.angle(130e3, 7)), 2)


def test_main_writes_the_chart(tmp_path, capsys):
    assert main(["--out", str(tmp_path)]) == 0
    assert (tmp_path / "model_map.png").stat().st_size > 10_000
    assert "PLACEHOLDER" in capsys.readouterr().out


def test_without_matplotlib_the_table_still_prints(tmp_path, capsys, monkeypatch):
    """matplotlib is an optional extra of the model: its absence skips only the chart."""
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)  # import now raises
    assert main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "chart skipped" in out and "vel_gripper_model[demo]" in out
    assert "130 kPa" in out and not (tmp_path / "model_map.png").exists()
