"""The sim's ``/diagnostics`` status, built from a session: pure, no node.

OK while running (the message says when the fingers press on each other: their tip
angles are then the contact's, below the model's free bend); WARN after a recovered
blow-up (substepping), when the driver's pressure stream went stale (the fingers
relaxed), or when the sim runs slower than :data:`RTF_WARN_FRACTION` of the requested
real-time factor; ERROR while a blow-up is latched (until ``reset``).
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from vel_gripper_common.names import FINGERS
from vel_gripper_sim.session import SimSession

#: Sim slower than this fraction of the requested real-time factor is a warning.
RTF_WARN_FRACTION = 0.9
HARDWARE_ID = "pymunk"


def physics_status(
    name: str,
    session: SimSession,
    rtf_measured: float,
    object_param: str,
    dropped_ticks: int = 0,
    published_ticks: int = 0,
) -> DiagnosticStatus:
    """The physics status: level, message and the figures behind them (``published_ticks``:
    periods stepped and published since start; ``dropped_ticks``: periods neither, the tick
    loop being too late)."""
    world = session.world
    st = session.state()
    wanted = session.pacing.real_time_factor
    status = DiagnosticStatus(name=name, hardware_id=HARDWARE_ID)
    if session.fault:
        status.level = DiagnosticStatus.ERROR
        status.message = f"latched: {session.fault} (call reset)"
    elif world.substeps > 1:
        status.level = DiagnosticStatus.WARN
        status.message = f"recovered from {world.instability_events} blow-up(s) by substepping"
    elif session.pressure_stale:
        status.level = DiagnosticStatus.WARN
        status.message = (
            f"no pressure reading for over {session.pressure_timeout_s:g} s: fingers relaxed "
            "(as the device would vent)"
        )
    elif rtf_measured < RTF_WARN_FRACTION * wanted:
        status.level = DiagnosticStatus.WARN
        status.message = f"running at {rtf_measured:.2f}x real time, {wanted}x requested"
    elif st.finger_contacts:
        status.level = DiagnosticStatus.OK
        status.message = (
            f"running; the fingers press on each other ({st.finger_contact_force_n:.2f} N): "
            "their tip angles are held by that contact, below the free bend"
        )
    else:
        status.level, status.message = DiagnosticStatus.OK, "running"
    status.values = [
        KeyValue(key=k, value=str(v))
        for k, v in (
            ("sim_time_s", f"{session.sim_time_s:.3f}"),
            ("real_time_factor_measured", f"{rtf_measured:.3f}"),
            ("real_time_factor_requested", wanted),
            ("dt_s", world.resolution.dt_s),
            ("segments_per_fold", world.resolution.segments_per_fold),
            ("inertia_scale", world.inertia_scale),
            # The resolution rule's choice now and the error it claims.
            ("fidelity_phase", world.phase.value),
            *(
                ()
                if world.fidelity is None
                else (
                    ("expected_force_error_pct", world.fidelity.expected_force_error_pct),
                    ("expected_position_error_mm", world.fidelity.expected_position_error_mm),
                )
            ),
            ("substeps", world.substeps),
            ("instability_events", world.instability_events),
            ("pressure_pa", world.pressure_pa),
            ("pressure_readings", session.pressure_readings),
            ("published_ticks", published_ticks),
            ("dropped_ticks", dropped_ticks),
            ("pressure_stale", session.pressure_stale),
            ("mode", world.mode.value),
            ("object", object_param),
            *(
                (f"{side}_contact_length_m", f"{finger.contact_length_m:.5f}")
                for side, finger in zip(FINGERS, st.fingers, strict=True)
            ),
            ("finger_contact_force_n", f"{st.finger_contact_force_n:.3f}"),
            ("finger_contacts", len(st.finger_contacts)),
        )
    ]
    return status
