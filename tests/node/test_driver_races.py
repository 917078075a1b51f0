"""Review D8, "success means applied": a setpoint or lock change that arrives within a few
ms of a mode switch, raced many times over DDS from the driver's own client node.

Each trial starts vented in full mode, sends ``set_tip_mode(true)`` and, offset by a few
ms either way, a ``pressure_kpa`` / ``tip_free_folds`` parameter set or a ``set_pressure``
call. Whatever order the driver serialises them in, once both have replied and the
motion is over, a successful reply must show as the value in force, and a refusal must
have left it unchanged. Before the fix the parameter replied successful and the hardware
worker dropped it behind the motion ("busy switching").
"""

from __future__ import annotations

import random
import time
from typing import Any

import pytest
from driver_helpers import NODE, NS, Harness
from harness import WAIT_S, wait_until
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_srvs.srv import SetBool

from vel_gripper_driver.state import Activity, Result
from vel_gripper_interfaces.srv import SetPressure

pytestmark = [pytest.mark.node, pytest.mark.timeout(300)]

TRIALS = 150
#: The second request goes this long after (negative: before) the mode switch [s].
OFFSETS_S = (-0.002, 0.006)
TARGET_KPA = 50.0
NEW_FREE_FOLDS = 5
DEFAULT_FREE_FOLDS = 3
SEED = 20261220
#: A vented chamber for the next trial (the mode switch limit is 3 kPa).
VENTED_KPA = 2.0


def _fire(tip: Any, other: Any, offset_s: float) -> tuple[Any, Any]:
    """Call ``tip()`` and ``other()`` ``offset_s`` apart (busy-waited: a sleep's granularity
    is coarser than the window); their futures."""
    calls = sorted(((0.0, "tip", tip), (offset_s, "other", other)), key=lambda x: x[0])
    t0 = time.perf_counter()
    futures: dict[str, Any] = {}
    for at, name, call in calls:
        while time.perf_counter() - t0 < at - calls[0][0]:
            pass
        futures[name] = call()
    return futures["tip"], futures["other"]


def _race(h: Harness, make_request: Any, in_force: Any, expected: Any, n: int) -> list[str]:
    """Run ``n`` trials; return the lies (success not in force, or refusal in force)."""
    rng = random.Random(SEED)
    tip = h.client.create_client(SetBool, f"{NS}/set_tip_mode")
    assert tip.wait_for_service(timeout_sec=WAIT_S)
    request = SetBool.Request(data=True)
    lies: list[str] = []
    accepted = 0
    for i in range(n):
        offset = rng.uniform(*OFFSETS_S)
        tip_f, other_f = _fire(lambda: tip.call_async(request), make_request, offset)
        wait_until(lambda f=tip_f, g=other_f: f.done() and g.done(), WAIT_S, "both replies")
        wait_until(lambda: h.snapshot.activity is Activity.IDLE, WAIT_S, "motion over")
        _drain(h)
        ok, reason = _outcome(other_f.result())
        value = in_force(h)
        accepted += ok
        if ok != (value == expected):
            lies.append(
                f"trial {i} offset {offset * 1e3:+.1f} ms: reply {ok} ({reason!r}), "
                f"in force {value!r}, set_tip_mode {tip_f.result().message!r}"
            )
        _reset(h)
    print(f"D8 race: {len(lies)} lies of {n} trials ({accepted} accepted)")
    h.client.destroy_client(tip)
    return lies


def _drain(h: Harness) -> None:
    """Wait until the worker has run everything queued so far (its queue is FIFO)."""
    worker = h.node._worker  # the worker itself: its queue order
    assert worker is not None
    assert worker.call(lambda _c: Result(True, "drained"), WAIT_S).ok


def _outcome(reply: Any) -> tuple[bool, str]:
    if isinstance(reply, SetParameters.Response):
        (result,) = reply.results
        return bool(result.successful), result.reason
    return bool(reply.success), reply.message


def _reset(h: Harness) -> None:
    assert h.trigger("vent").success
    h.wait_for(lambda: h.device.true_pressure_kpa() < VENTED_KPA, "vented")
    wait_until(lambda: h.snapshot.pressure_kpa < VENTED_KPA, WAIT_S, "vented reading")
    assert h.set_tip_mode(False).success
    result = h.set_param("tip_free_folds", DEFAULT_FREE_FOLDS)
    assert result.successful, result.reason


def _param_request(h: Harness, name: str, value: Any) -> Any:
    client = h.client.create_client(SetParameters, f"{NODE}/set_parameters")
    assert client.wait_for_service(timeout_sec=WAIT_S)
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return lambda: client.call_async(request)


@pytest.fixture
def h():
    harness = Harness(**{"mock.tau_s": 0.01})
    yield harness
    harness.close()


def test_a_pressure_kpa_set_raced_against_a_mode_switch_never_lies(h):
    lies = _race(
        h,
        _param_request(h, "pressure_kpa", TARGET_KPA),
        lambda h: h.snapshot.setpoint_kpa,
        TARGET_KPA,
        TRIALS,
    )
    assert not lies, "\n".join(lies)
    # And the parameter reads the setpoint in force (vented by the last reset).
    h.wait_for(lambda: h.get_param("pressure_kpa") == h.snapshot.setpoint_kpa == 0.0, "mirror")


def test_a_tip_free_folds_set_raced_against_a_mode_switch_never_lies(h):
    lies = _race(
        h,
        _param_request(h, "tip_free_folds", NEW_FREE_FOLDS),
        lambda h: h.snapshot.config.tip_free_folds,
        NEW_FREE_FOLDS,
        TRIALS,
    )
    assert not lies, "\n".join(lies)


def test_a_set_pressure_call_raced_against_a_mode_switch_never_lies(h):
    client = h.client.create_client(SetPressure, f"{NS}/set_pressure")
    assert client.wait_for_service(timeout_sec=WAIT_S)
    request = SetPressure.Request(pressure_kpa=TARGET_KPA, settle_timeout_s=0.0)
    lies = _race(
        h,
        lambda: client.call_async(request),
        lambda h: h.snapshot.setpoint_kpa,
        TARGET_KPA,
        TRIALS,
    )
    assert not lies, "\n".join(lies)
