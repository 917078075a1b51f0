"""The live node's frame pacing, on a simulated clock: the sim's joint states (100 Hz; 60,
52 and 30 Hz as on a loaded machine) and the 50 Hz timer at every phase against them.
The rule it replaced gives 42-43 frames a second here at 100 Hz, and 39-40 at 52 Hz."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vel_gripper_live.pacing import FramePacer

PERIOD_S = 0.02  # the default 50 frames a second
#: The sim's joint states: 100 Hz, and slowed by load (to just over the frame rate, under).
INPUT_PERIODS_S = (0.01, 1.0 / 60.0, 1.0 / 52.0, 1.0 / 30.0)
#: Jittered inputs leave a few slots empty: the rate's floor against the slower of the two.
MIN_RATE_FRACTION = 0.97
#: Frames the timer sends (a gap in the inputs over a period), at most, of all frames.
MAX_TICK_FRAMES = 0.02
RUN_S = 10.0
#: Inputs jitter by up to this (s) on a loaded machine.
JITTER_S = 0.004


def frame_times(
    pacer: FramePacer, phase_s: float, seed: int, input_period_s: float = 0.01
) -> list[tuple[float, str]]:
    """Merge the inputs' and the timer's events in time; when frames go out, and on what."""
    rng = np.random.default_rng(seed)
    n_in = int(RUN_S / input_period_s)
    inputs = np.arange(n_in) * input_period_s + rng.uniform(0.0, JITTER_S, n_in) + 1.0
    ticks = np.arange(int(RUN_S / PERIOD_S)) * PERIOD_S + phase_s + 1.0
    events = sorted([(t, "in") for t in inputs] + [(t, "tick") for t in ticks])
    sent = []
    for t, kind in events:
        if pacer.changed(t) if kind == "in" else pacer.tick(t):
            pacer.sent(t)
            sent.append((t, kind))
    return sent


@pytest.mark.parametrize("input_period_s", INPUT_PERIODS_S)
@pytest.mark.parametrize("phase_s", np.linspace(0.0, PERIOD_S, 9, endpoint=False))
def test_the_frame_rate_is_the_slower_of_the_inputs_and_the_cap(phase_s, input_period_s):
    seed = int(phase_s * 1e4)
    sent = frame_times(FramePacer(PERIOD_S), float(phase_s), seed, input_period_s)
    rate_hz = len(sent) / RUN_S
    expected_hz = min(1.0 / input_period_s, 1.0 / PERIOD_S)
    assert MIN_RATE_FRACTION * expected_hz <= rate_hz <= 1.0 / PERIOD_S + 1.0 / RUN_S, rate_hz
    # Frames go at an input, carrying a state that has not waited: the timer's are few.
    ticks = sum(kind == "tick" for _, kind in sent)
    assert ticks <= MAX_TICK_FRAMES * len(sent), ticks


def test_no_second_window_holds_more_than_the_rate_plus_one():
    sent = np.array([t for t, _ in frame_times(FramePacer(PERIOD_S), 0.013, seed=3)])
    per_window = np.searchsorted(sent, sent + 1.0) - np.arange(len(sent))
    assert per_window.max() <= 1.0 / PERIOD_S + 1


def test_a_change_in_a_used_slot_waits_for_the_next_change_or_a_quiet_period():
    pacer = FramePacer(PERIOD_S)
    assert pacer.changed(1.001)  # the first input: no wait
    pacer.sent(1.001)
    assert not pacer.changed(1.015)  # the same slot: it waits
    assert not pacer.tick(1.021)  # a newer change may come within the period
    assert pacer.changed(1.025)  # it did: its frame goes at once
    pacer.sent(1.025)
    assert not pacer.changed(1.035)  # the burst's last change, in a used slot
    assert not pacer.tick(1.045)
    assert pacer.tick(1.055)  # quiet for a period: the trailing frame
    pacer.sent(1.055)
    assert not pacer.tick(1.075)  # nothing new: no frame


def test_a_frame_sent_for_another_reason_takes_its_slot():
    pacer = FramePacer(PERIOD_S)
    pacer.sent(2.005)  # the turn to stale
    assert not pacer.changed(2.010)
    assert pacer.tick(2.031)


@pytest.mark.parametrize("period_s", [0.0, -0.02, math.nan, math.inf])
def test_a_period_that_is_not_finite_and_positive_is_refused_naming_it(period_s):
    with pytest.raises(ValueError, match=f"frame period {period_s}"):
        FramePacer(period_s)
