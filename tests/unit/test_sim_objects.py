"""Object specs: presets, YAML mappings, and errors that name the value and the limit."""

import math

import pytest

from vel_gripper_sim.objects import PRESETS, ObjectSpec, parse_object_spec


def test_none_and_presets():
    assert parse_object_spec("none") is None
    assert parse_object_spec("  ") is None
    spec = parse_object_spec("spray_bottle_435g")
    assert spec is PRESETS["spray_bottle_435g"]
    assert spec.mass_kg == pytest.approx(0.435)


def test_paper_masses():
    grams = {name: round(spec.mass_kg * 1e3) for name, spec in PRESETS.items()}
    for name, g in (("plate_22g", 22), ("knife_78g", 78), ("block_202g", 202)):
        assert grams[name] == g
    assert grams["block_207g"] == 207 and grams["spray_bottle_435g"] == 435


def test_yaml_mapping_round_trip():
    spec = parse_object_spec("{shape: cylinder, diameter_m: 0.05, mass_kg: 0.2, friction: 0.6}")
    assert spec == ObjectSpec("cylinder", 0.2, 0.6, diameter_m=0.05)
    assert spec.min_radius_m == pytest.approx(0.025)
    assert math.isinf(PRESETS["block_202g"].min_radius_m)
    poly = parse_object_spec(
        "{shape: polygon, mass_kg: 0.1, vertices_m: [[0, 0], [0.03, 0], [0.0, 0.04]]}"
    )
    assert poly.extent_m == pytest.approx((0.03, 0.04))
    assert parse_object_spec(str(poly.to_dict())) == poly


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("{shape: donut, mass_kg: 0.1}", "shape 'donut' is not one of"),
        (
            "{shape: cylinder, mass_kg: 0.1}",
            r"diameter_m = None must be a number in \[0.001, 0.5\]",
        ),
        (
            "{shape: cylinder, mass_kg: 0.1, diameter_m: 0.9}",
            r"diameter_m = 0.9 is outside \[0.001, 0.5\]",
        ),
        ("{shape: block, mass_kg: -1, width_m: 0.1, height_m: 0.1}", "mass_kg = -1 is outside"),
        ("{shape: ball, mass_kg: 0.1, diameter_m: 0.05, friction: 3}", "friction = 3 is outside"),
        (
            "{shape: ball, mass_kg: 0.1, diameter_m: 0.05, colour: red}",
            r"unknown keys \['colour'\]",
        ),
        ("{shape: polygon, mass_kg: 0.1, vertices_m: [[0, 0], [1, 1]]}", "polygon has 2 vertices"),
        ("{shape: polygon, mass_kg: 0.1, vertices_m: [1, 2, 3]}", "must be a list of"),
        ("banana", "neither 'none', a preset"),
        ("{shape: [", "not valid YAML"),
        ("{diameter_m: 0.05}", "needs at least 'shape' and 'mass_kg'"),
    ],
)
def test_bad_specs_name_the_problem(text, match):
    with pytest.raises(ValueError, match=match):
        parse_object_spec(text)


DEEP = "{a: " * 600 + "1" + "}" * 600  # the review's 1,208-byte value (D3)
# The review's alias bomb (D15): nine levels, each nine references to the one before.
BOMB = "a: &a [x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(8)
)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (DEEP, "nested deeper than 3 levels"),
        (BOMB, "anchors and aliases are not allowed"),
        ("{shape: cylinder, mass_kg: 0.1, name: " + "x" * 20_000 + "}", "longer than 16384"),
    ],
)
def test_hostile_specs_are_refused_briefly(text, match):
    """D3 (RecursionError killed the sim) and D15 (a 39 MB refusal): refused with a reason
    that quotes at most an excerpt of the value."""
    with pytest.raises(ValueError, match=match) as info:
        parse_object_spec(text)
    assert len(str(info.value)) < 400


def test_a_long_bad_value_is_quoted_as_an_excerpt():
    with pytest.raises(ValueError, match=r"\.\.\. \(5002 characters\)") as info:
        parse_object_spec("{shape: " + "q" * 5000 + ", mass_kg: 0.1}")
    assert len(str(info.value)) < 400
