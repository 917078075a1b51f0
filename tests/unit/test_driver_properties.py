"""Hypothesis: random command sequences never raise and never exceed the pressure cap."""

import math

from harness import FakeClock
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vel_gripper_driver.controller import Controller
from vel_gripper_driver.mock import MockBackend, MockConfig, MockFault
from vel_gripper_driver.state import ControllerConfig

CAP_KPA = 130.0

values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-10.0, max_value=200.0),
    st.integers(min_value=-1000, max_value=1000),
    st.text(max_size=5),
    st.none(),
    st.booleans(),
)
actions = st.one_of(
    st.tuples(st.just("param"), values),
    st.tuples(st.just("stream"), values),
    st.tuples(st.just("mode"), st.booleans()),
    st.tuples(st.just("vent"), st.none()),
    st.tuples(st.just("home"), st.none()),
    st.tuples(st.just("recover"), st.none()),
    st.tuples(st.just("fault"), st.sampled_from(list(MockFault))),
    st.tuples(st.just("clear"), st.none()),
    st.tuples(st.just("wait"), st.floats(min_value=0.0, max_value=1.0)),
    st.tuples(st.just("tip_free_folds"), st.integers(min_value=-2, max_value=12)),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(actions, max_size=30), st.floats(min_value=60.0, max_value=400.0))
def test_no_exception_and_pressure_never_exceeds_the_cap(sequence, supply_kpa):
    clock = FakeClock(0.0)
    backend = MockBackend(
        MockConfig(tau_s=0.05, supply_kpa=supply_kpa, noise_kpa=0.5, speed_mm_per_s=300.0),
        clock=clock,
    )
    ctrl = Controller(
        backend,
        ControllerConfig(max_pressure_kpa=CAP_KPA, setpoint_timeout_s=0.2, motion_timeout_s=1.0),
        clock=clock,
    )
    ctrl.step()
    for kind, arg in sequence:
        if kind in ("param", "stream"):
            result = ctrl.set_setpoint(arg, kind)
            if not result.ok:
                assert result.message
        elif kind == "mode":
            ctrl.request_mode(arg)
        elif kind == "vent":
            assert ctrl.vent().ok
        elif kind == "home":
            ctrl.home()
        elif kind == "recover":
            ctrl.recover()
        elif kind == "fault":
            backend.device.inject(arg)
        elif kind == "clear":
            backend.device.clear()
        elif kind == "tip_free_folds":
            ctrl.reconfigure(tip_free_folds=arg)
        else:
            for _ in range(int(arg / 0.01)):
                clock.t += 0.01
                ctrl.step()
                ctrl.take_motion_result()
                assert backend.device.true_pressure_kpa() <= CAP_KPA
        snap = ctrl.step()
        assert 0.0 <= snap.setpoint_kpa <= CAP_KPA
        assert math.isfinite(snap.setpoint_kpa)
        assert backend.device.true_pressure_kpa() <= CAP_KPA
        assert 1 <= ctrl.config.tip_free_folds < ctrl.config.n_folds
