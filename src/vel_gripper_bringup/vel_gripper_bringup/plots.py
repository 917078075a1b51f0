"""The pictures a user looks at: the timeline of a run and the pose of a grasp.

- :func:`chart_timeline`: pressure with its setpoint, both tip angles, and the contact
  forces (on the object, and between the fingers) against time; each step of the run as
  a shaded span, its label above the plot on one of two rows so that labels never collide.
- :func:`chart_pose`: the sim's markers in the plane (fingers, palm, object, each contact
  point with its force arrow) with the pressure, mode and lock written on the picture.
- :func:`chart_grasp`: both side by side, for ``vel-gripper grasp --plot``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.patches import Circle, FancyArrow, Polygon
from visualization_msgs.msg import Marker

from vel_gripper_bringup.readout import lock_text
from vel_gripper_bringup.recorder import Sample
from vel_gripper_bringup.state import GripperState

#: Marker namespaces the sim publishes (vel_gripper_sim.markers) and their colours here.
FINGER_COLOUR, OBJECT_COLOUR, PALM_COLOUR = "tab:blue", "tab:brown", "0.4"
CONTACT_COLOURS = {"contacts": "tab:green", "finger_contacts": "tab:red"}
DPI = 120


def chart_timeline(
    samples: Sequence[Sample], events: Sequence[tuple[float, str]], title: str, path: Path
) -> None:
    """Pressure and setpoint, tip angles and contact forces against time, steps as spans."""
    fig, (ax_p, ax_a, ax_f) = plt.subplots(3, 1, figsize=(11, 7.5), sharex=True)
    if samples:
        t = [s.t_s for s in samples]
        ax_p.plot(t, [s.pressure_kpa for s in samples], color="C3", label="measured")
        ax_p.plot(t, [_nan(s.setpoint_kpa) for s in samples], "k--", lw=1, label="setpoint")
        ax_a.plot(t, [math.degrees(s.left_rad) for s in samples], label="left finger")
        ax_a.plot(t, [math.degrees(s.right_rad) for s in samples], "--", label="right finger")
        ax_f.plot(
            t,
            [_nan(s.object_force_n) for s in samples],
            color="tab:green",
            label="on the object (grasp_wrench)",
        )
        ax_f.plot(
            t,
            [_nan(s.finger_force_n) for s in samples],
            color="tab:red",
            label="between the fingers (1 Hz)",
        )
    end_s = samples[-1].t_s if samples else (events[-1][0] if events else 1.0)
    _spans(ax_p, [ax_a, ax_f], events, end_s)
    ax_p.set(ylabel="pressure [kPa]")
    ax_a.set(ylabel="tip angle [deg]")
    ax_f.set(xlabel="time [s]", ylabel="contact force [N]")
    for ax in (ax_p, ax_a, ax_f):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(title, y=0.995)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _spans(
    top: Axes, others: list[Axes], events: Sequence[tuple[float, str]], end_s: float
) -> None:
    """Each event opens a span to the next; labels on two alternating rows above ``top``."""
    for i, (start, label) in enumerate(events):
        stop = events[i + 1][0] if i + 1 < len(events) else end_s
        for ax in (top, *others):
            ax.axvspan(start, stop, color="0.92" if i % 2 else "0.85", lw=0, zorder=0)
        row = 1.02 + 0.09 * (i % 2)
        top.text(
            start,
            row,
            label,
            transform=top.get_xaxis_transform(),
            fontsize=7,
            va="bottom",
            clip_on=False,
        )


def _nan(value: float | None) -> float:
    return math.nan if value is None else value


def _yaw(m: Marker) -> float:
    return 2.0 * math.atan2(m.pose.orientation.z, m.pose.orientation.w)


def _draw_box(ax: Axes, m: Marker, colour: str) -> None:
    x, y = m.pose.position.x * 1e3, m.pose.position.y * 1e3
    hx, hy = m.scale.x * 500.0, m.scale.y * 500.0
    c, s = math.cos(_yaw(m)), math.sin(_yaw(m))
    corners = [
        (x + c * u - s * v, y + s * u + c * v)
        for u, v in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
    ]
    ax.add_patch(Polygon(corners, closed=True, fc=colour, alpha=0.6, ec="k", lw=0.3))


def draw_markers(ax: Axes, markers: Sequence[Marker]) -> None:
    """The sim's markers in the plane, in mm."""
    for m in markers:
        if m.action == Marker.DELETEALL:
            continue
        if m.type == Marker.CUBE:
            colour = {"palm": PALM_COLOUR, "object": OBJECT_COLOUR}.get(m.ns, FINGER_COLOUR)
            _draw_box(ax, m, colour)
        elif m.type == Marker.CYLINDER:
            centre = (m.pose.position.x * 1e3, m.pose.position.y * 1e3)
            ax.add_patch(Circle(centre, m.scale.x * 500.0, fc=OBJECT_COLOUR, alpha=0.6, ec="k"))
        elif m.type == Marker.LINE_STRIP:
            ax.plot(
                [p.x * 1e3 for p in m.points], [p.y * 1e3 for p in m.points], color=OBJECT_COLOUR
            )
        elif m.type == Marker.SPHERE:
            ax.plot(
                m.pose.position.x * 1e3,
                m.pose.position.y * 1e3,
                "o",
                ms=3,
                color=CONTACT_COLOURS.get(m.ns, "k"),
            )
        elif m.type == Marker.ARROW and len(m.points) == 2:
            a, b = m.points
            ax.add_patch(
                FancyArrow(
                    a.x * 1e3,
                    a.y * 1e3,
                    (b.x - a.x) * 1e3,
                    (b.y - a.y) * 1e3,
                    width=0.4,
                    head_width=1.6,
                    length_includes_head=True,
                    color=CONTACT_COLOURS.get(m.ns, "k"),
                )
            )


def _pose_axes(ax: Axes, markers: Sequence[Marker], title: str, caption: str) -> None:
    draw_markers(ax, markers)
    ax.set(title=title, xlabel="x [mm]", ylabel="y [mm]", aspect="equal")
    ax.autoscale_view()
    ax.grid(alpha=0.3)
    ax.text(
        0.02,
        0.02,
        caption + "\narrows: contact force, 2 mm/N",
        transform=ax.transAxes,
        fontsize=7,
        va="bottom",
        bbox={"fc": "white", "alpha": 0.8, "lw": 0},
    )


def chart_pose(markers: Sequence[Marker], title: str, caption: str, path: Path) -> None:
    """The pose: fingers, palm, object and contacts, with ``caption`` (pressure, mode, lock)."""
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    _pose_axes(ax, markers, title, caption)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def chart_grasp(
    markers: Sequence[Marker], samples: Sequence[Sample], title: str, caption: str, path: Path
) -> None:
    """A grasp's final pose beside its pressure and contact force against time."""
    fig, (ax_pose, ax_t) = plt.subplots(1, 2, figsize=(11, 5), width_ratios=(1, 1.4))
    _pose_axes(ax_pose, markers, "final pose", caption)
    if samples:
        t = [s.t_s for s in samples]
        ax_t.plot(t, [s.pressure_kpa for s in samples], color="C3", label="pressure [kPa]")
        ax_t.plot(t, [_nan(s.setpoint_kpa) for s in samples], "k--", lw=1, label="setpoint [kPa]")
        ax_f = ax_t.twinx()
        ax_f.plot(
            t,
            [_nan(s.object_force_n) for s in samples],
            color="tab:green",
            label="force on the object [N]",
        )
        ax_f.set_ylabel("force on the object [N]")
        ax_f.legend(fontsize=7, loc="lower right")
    ax_t.set(xlabel="time [s]", ylabel="pressure [kPa]", title="pressure and force")
    ax_t.grid(alpha=0.3)
    ax_t.legend(fontsize=7, loc="upper left")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def caption_of(state: GripperState) -> str:
    """The caption of a pose picture: the pressure and lock of ``state`` now
    (:func:`lock_caption`; the lock from the driver's status, '-' before the first)."""
    status = state.status
    return lock_caption(
        state.pressure_kpa,
        None if status is None else status.free_folds,
        None if status is None else status.locked_folds,
    )


def lock_caption(pressure_kpa: float | None, free: int | None, locked: int | None) -> str:
    """``60.0 kPa, 3 free, 7 locked folds`` (a '-' for what is unknown). The lock is said
    in folds, as every reply says it: the mode topic reads "tip" for any lock, and tip mode
    means the configured tip lock only."""
    p = "-" if pressure_kpa is None else f"{pressure_kpa:.1f}"
    lock = "lock -" if free is None or locked is None else lock_text(free, locked)
    return f"{p} kPa, {lock}"
