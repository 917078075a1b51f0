"""Each node's README parameter table is the one generated from its declarations, and the
driver's config fields are declared once: on ControllerConfig, read back by the node."""

from __future__ import annotations

import re

import pytest
from harness import readme_table

from vel_gripper_common.fields import config_from, param_fields
from vel_gripper_driver import params as driver_params
from vel_gripper_driver.state import ControllerConfig
from vel_gripper_sim import params as sim_params


@pytest.mark.parametrize(
    ("package", "make"),
    [("vel_gripper_driver", driver_params.markdown), ("vel_gripper_sim", sim_params.markdown)],
)
def test_the_readme_table_is_the_generated_one(package, make):
    assert readme_table(package) == make(), (
        f"regenerate src/{package}/README.md's table: python -m {package}.params"
    )


def test_every_declared_driver_parameter_is_in_the_table_once():
    rows = [*driver_params.LIMITS, *driver_params.table(130.0, 10)]
    names = [r.name for r in rows]
    assert len(names) == len(set(names))
    table = driver_params.markdown()
    for name in names:
        assert table.count(f"| `{name}` |") == 1, name


def test_the_config_fields_are_the_driver_parameters_with_their_defaults_and_flags():
    rows = {r.name: r for r in (*driver_params.LIMITS, *driver_params.table(130.0, 10))}
    for f in param_fields(ControllerConfig):
        row = rows[f.name]
        assert row.default == f.default and row.read_only == f.meta.read_only, f.name
    assert rows["tip_free_folds"].int_range == (1, 9)
    assert rows["max_pressure_kpa"].float_range == (1.0, driver_params.RATED_PRESSURE_KPA)


def test_config_from_reads_every_field_and_keeps_what_is_given():
    values = {"setpoint_timeout_s": 2.0, "n_folds": 12, "tip_free_folds": 4}
    config = config_from(
        ControllerConfig,
        lambda name: values.get(name, getattr(ControllerConfig(), name)),
        max_pressure_kpa=90.0,
    )
    assert config.setpoint_timeout_s == 2.0 and config.n_folds == 12
    assert config.tip_free_folds == 4 and config.max_pressure_kpa == 90.0


def test_a_bar_in_a_doc_is_escaped_so_the_table_keeps_its_columns():
    row = next(
        line for line in driver_params.markdown().splitlines() if line.startswith("| `backend`")
    )
    assert "mock \\| serial" in row
    assert len(re.split(r"(?<!\\)\|", row)) == 7


@pytest.mark.parametrize(
    "package", ["vel_gripper_controller", "vel_gripper_driver", "vel_gripper_sim"]
)
def test_a_generated_table_has_the_shared_header(package):
    assert readme_table(package).startswith("| name | default | range | read-only | what |")
