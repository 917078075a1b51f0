"""Closed-loop grasp: ramp the pressure until the fingers stall on the object, then hold.

Contact is read from the joint states: a free finger bends as the model
predicts for the measured pressure, so when both fingers fall short of that
by :attr:`GraspSettings.contact_deficit_rad` (and by a fraction of the free
angle) for a few samples in a row, they are pressing on something. The ramp
streams ``pressure_setpoint`` (so the driver's watchdog vents if this client
dies mid-ramp); the hold is a ``pressure_kpa`` parameter set, which the driver
keeps without a stream. Any ERROR on ``/diagnostics`` in this gripper's namespace
(a latched driver fault, a sim blow-up) ends the grasp with a failure naming the
status, instead of a hang.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from std_msgs.msg import Float64

from vel_gripper_bringup.client import GripperClient, GripperState, GripperUnavailableError
from vel_gripper_common import names, qos
from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS, GripperMode, locked_folds
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_model import PAPER_TESTED_MAX_PRESSURE_PA, FingerModel

#: Stream rate of the ramp's setpoints; well inside the driver's 0.5 s watchdog.
STREAM_RATE_HZ = 50.0
#: How long a mode switch may take (vent, move the lock, restore).
MODE_TIMEOUT_S = 10.0
#: Vented enough for the driver to move the tendon lock (its limit is 3 kPa).
VENTED_KPA = 2.0
#: Below this the fingers barely move, so a shortfall says nothing about contact.
MIN_CONTACT_PRESSURE_KPA = 2.0
#: A pressure within this fraction of its command counts as reached (the regulator's lag).
REACHED_FRACTION = 0.95
_DIAG_ERROR = 2


@dataclass(frozen=True)
class GraspSettings:
    mode: GripperMode = GripperMode.FULL
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS
    max_pressure_kpa: float = PAPER_TESTED_MAX_PRESSURE_PA / PA_PER_KPA
    ramp_kpa_per_s: float = 25.0
    squeeze_kpa: float = 15.0  # added to the contact pressure for the hold
    contact_deficit_rad: float = 0.08
    contact_fraction: float = 0.1
    contact_samples: int = 5
    settle_s: float = 1.0  # after reaching the hold pressure
    timeout_s: float = 30.0

    def __post_init__(self) -> None:
        # Accept "full"/"tip" strings too; ValueError names a bad one.
        object.__setattr__(self, "mode", GripperMode(self.mode))


@dataclass(frozen=True)
class GraspResult:
    success: bool
    reason: str
    contact_pressure_kpa: float | None
    hold_pressure_kpa: float | None
    left_angle_rad: float | None
    right_angle_rad: float | None
    elapsed_s: float


def _shortfall(state: GripperState, model: FingerModel, locked: int) -> tuple[float, float] | None:
    """(free-bending angle at the measured pressure, smaller finger shortfall from it), rad."""
    left, right = state.finger_angle_rad("left"), state.finger_angle_rad("right")
    if left is None or right is None or state.pressure_kpa is None:
        return None
    # Sensor noise may read slightly outside the model's domain; clamp it in.
    p_pa = min(max(state.pressure_kpa * PA_PER_KPA, 0.0), model.domain.max_pressure_pa)
    free = float(model.angle(p_pa, locked))
    return free, min(free - left, free - right)


def _fault(state: GripperState) -> str | None:
    """The ERROR statuses on /diagnostics, each named as its node reports it, or None."""
    bad = [f"{n}: {d.message}" for n, d in state.diagnostics.items() if d.level >= _DIAG_ERROR]
    return "fault on /diagnostics: " + "; ".join(bad) if bad else None


def grasp(
    client: GripperClient, settings: GraspSettings | None = None, model: FingerModel | None = None
) -> GraspResult:
    """Run one grasp; a failed grasp is a result with its reason, not an exception."""
    return _Grasp(client, settings or GraspSettings(), model or FingerModel()).run()


class _Grasp:
    def __init__(self, client: GripperClient, settings: GraspSettings, model: FingerModel) -> None:
        self.client, self.s, self.model = client, settings, model
        self.locked = locked_folds(model.geometry.n_folds, settings.tip_free_folds, settings.mode)
        self.start = time.monotonic()
        self.contact_kpa: float | None = None
        self.hold_kpa: float | None = None
        self.why = ""  # why the ramp stopped without contact

    def result(self, ok: bool, why: str) -> GraspResult:
        if not ok:
            self.client.trigger(names.VENT_SERVICE)
        snap = self.client.snapshot()
        return GraspResult(
            ok,
            why,
            self.contact_kpa,
            self.hold_kpa,
            snap.finger_angle_rad("left"),
            snap.finger_angle_rad("right"),
            time.monotonic() - self.start,
        )

    def run(self) -> GraspResult:
        c, s = self.client, self.s
        try:
            # The lock moves only vented (the driver refuses otherwise), so vent and wait.
            c.trigger(names.VENT_SERVICE)
            c.wait_for(
                lambda st: st.pressure_kpa is not None and st.pressure_kpa < VENTED_KPA,
                MODE_TIMEOUT_S,
                f"pressure below {VENTED_KPA:g} kPa after vent",
            )
            reply = c.set_tip_mode(s.mode is GripperMode.TIP, timeout_s=MODE_TIMEOUT_S)
            if not reply.success:
                return self.result(False, f"mode {s.mode} refused: {reply.message}")
            c.wait_for(lambda st: st.mode == s.mode, MODE_TIMEOUT_S, f"mode {s.mode}")
            c.wait_for(lambda st: st.joint_state_count > 0, MODE_TIMEOUT_S, "joint_states")
            topic = names.service_path(c.namespace or "/", names.PRESSURE_SETPOINT_TOPIC)
            pub = c.node.create_publisher(Float64, topic, qos.COMMAND_STREAM)
            try:
                if not self.ramp_to_contact(pub):
                    return self.result(False, self.why)
            finally:
                c.node.destroy_publisher(pub)
            return self.hold()
        except GripperUnavailableError as exc:
            fault = _fault(c.snapshot())
            return self.result(False, fault or str(exc))

    def ramp_to_contact(self, pub: Any) -> bool:
        """Stream a rising setpoint until contact; False (with ``self.why``) if none."""
        s, period = self.s, 1.0 / STREAM_RATE_HZ
        in_contact, command, next_t = 0, 0.0, time.monotonic()
        last_kpa = 0.0  # the last reading that counted towards contact
        while in_contact < s.contact_samples:
            state = self.client.snapshot()
            fault = _fault(state)
            if fault:
                self.why = fault
                return False
            if time.monotonic() - self.start > s.timeout_s:
                self.why = f"no contact within {s.timeout_s:g} s"
                return False
            measured = state.pressure_kpa  # None until the first reading: no evidence yet
            reached = measured is not None and measured >= REACHED_FRACTION * command
            if command >= s.max_pressure_kpa and reached:
                self.why = f"no contact up to {s.max_pressure_kpa:g} kPa"
                return False
            shortfall = _shortfall(state, self.model, self.locked)
            if shortfall and measured is not None and measured > MIN_CONTACT_PRESSURE_KPA:
                last_kpa = measured
                free, short = shortfall
                limit = max(s.contact_deficit_rad, s.contact_fraction * free)
                in_contact = in_contact + 1 if short > limit else 0
            command = min(command + s.ramp_kpa_per_s * period, s.max_pressure_kpa)
            pub.publish(Float64(data=command))
            next_t += period
            time.sleep(max(next_t - time.monotonic(), 0.0))  # pacing the stream, not waiting
        self.contact_kpa = last_kpa
        return True

    def hold(self) -> GraspResult:
        """Hold at contact + squeeze with a parameter set, and wait until it is reached."""
        assert self.contact_kpa is not None
        s = self.s
        self.hold_kpa = hold = min(self.contact_kpa + s.squeeze_kpa, s.max_pressure_kpa)
        reply = self.client.set_pressure_kpa(hold)
        if not reply.success:
            return self.result(False, f"hold refused: {reply.message}")
        self.client.wait_for(
            lambda st: st.pressure_kpa is not None and st.pressure_kpa >= REACHED_FRACTION * hold,
            s.settle_s + hold / s.ramp_kpa_per_s,
            f"pressure {hold:.1f} kPa",
        )
        fault = _fault(self.client.snapshot())
        if fault:
            return self.result(False, f"driver fault: {fault}")
        return self.result(True, f"contact at {self.contact_kpa:.1f} kPa, holding {hold:.1f} kPa")
