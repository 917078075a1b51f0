"""The sim's diagnostics status, markers and parameter table, built without a node."""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from visualization_msgs.msg import Marker

from vel_gripper_model import FingerModel
from vel_gripper_sim.diagnostics import physics_status
from vel_gripper_sim.markers import world_markers
from vel_gripper_sim.objects import PRESETS
from vel_gripper_sim.params import sim_parameters
from vel_gripper_sim.session import Pacing, SimSession
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()
N = MODEL.geometry.n_folds


def session(**scene) -> SimSession:
    return SimSession(MODEL, SceneConfig(**scene), Pacing(2.0))


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def test_running_at_the_requested_rate_is_ok():
    status = physics_status("sim: physics", session(), 2.0, "none")
    assert status.level == DiagnosticStatus.OK and status.message == "running"
    v = values(status)
    assert v["real_time_factor_requested"] == "2.0" and v["real_time_factor_measured"] == "2.000"
    assert v["mode"] == "full" and v["object"] == "none"
    assert {"left_contact_length_m", "right_contact_length_m"} <= set(v)


def test_the_resolution_rules_choice_and_claimed_error_are_reported():
    free = values(physics_status("sim: physics", session(), 2.0, "none"))
    assert free["fidelity_phase"] == "quasi_static" and "expected_force_error_pct" not in free
    held = session(obj=PRESETS["spray_bottle_435g"], opening_m=0.066)
    v = values(physics_status("sim: physics", held, 2.0, "spray_bottle_435g"))
    fid = held.world.fidelity
    assert fid is not None and v["fidelity_phase"] == held.world.phase.value
    assert v["expected_force_error_pct"] == str(fid.expected_force_error_pct) == "1.0"
    assert v["expected_position_error_mm"] == str(fid.expected_position_error_mm) == "0.3"
    fixed = session(obj=PRESETS["spray_bottle_435g"], opening_m=0.066, adaptive=False)
    v = values(physics_status("sim: physics", fixed, 2.0, "spray_bottle_435g"))
    assert "expected_force_error_pct" not in v  # the fixed rule claims no error


def test_falling_behind_warns_with_both_rates():
    status = physics_status("sim: physics", session(), 1.7, "none")
    assert status.level == DiagnosticStatus.WARN
    assert status.message == "running at 1.70x real time, 2.0x requested"


def test_a_latched_fault_is_an_error_that_says_reset():
    s = session()
    s.fault = "simulation blew up"
    status = physics_status("sim: physics", s, 2.0, "none")
    assert status.level == DiagnosticStatus.ERROR
    assert status.message == "latched: simulation blew up (call reset)"


def test_markers_one_cube_per_segment_and_the_object():
    s = session(opening_m=0.06, obj=PRESETS["block_202g"])
    out = world_markers(s.world, Time(sec=3), "palm")
    kinds = [(m.ns, m.type) for m in out.markers]
    k = s.world.resolution.segments_per_fold
    assert kinds.count(("left_finger", Marker.CUBE)) == N * k
    assert kinds.count(("right_finger", Marker.CUBE)) == N * k
    assert kinds[-1] == ("object", Marker.CUBE)
    assert all(m.header.frame_id == "palm" and m.header.stamp.sec == 3 for m in out.markers)


def test_tip_free_folds_range_is_the_shared_one():
    spec = next(p for p in sim_parameters(N) if p.name == "tip_free_folds")
    assert spec.int_range == (1, N - 1) and spec.default == 3
