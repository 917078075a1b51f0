"""The live view's guard: which client messages pass to foxglove-sdk's server."""

from __future__ import annotations

import json

import pytest

from vel_gripper_live.guard import MAX_SUBSCRIPTIONS, refusal


@pytest.mark.parametrize(
    "message",
    [
        {"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 3}]},
        {"op": "subscribe", "subscriptions": [{"id": i, "channelId": i} for i in range(5)]},
        {"op": "unsubscribe", "subscriptionIds": [1, 2]},
        {"op": "unsubscribe", "subscriptionIds": []},
    ],
)
def test_what_the_page_and_the_foxglove_app_send_passes(message):
    assert refusal(json.dumps(message)) is None


@pytest.mark.parametrize(
    ("message", "why"),
    [
        (b"\x01\x00\x00\x00", "binary messages are not accepted"),
        ("{not json", "not JSON"),
        ("[1, 2]", "not a JSON object"),
        ('"subscribe"', "not a JSON object"),
        (json.dumps({"op": "advertise", "channels": []}), "'advertise' is not one of"),
        (json.dumps({"subscriptions": []}), "'None' is not one of"),
        (json.dumps({"op": "subscribe", "subscriptions": []}), "must be a list of 1.."),
        (json.dumps({"op": "subscribe", "subscriptions": "all"}), "must be a list"),
        (json.dumps({"op": "subscribe", "subscriptions": [{"id": "1", "channelId": 1}]}), "is not"),
        (
            json.dumps({"op": "subscribe", "subscriptions": [{"id": True, "channelId": 1}]}),
            "is not",
        ),
        (json.dumps({"op": "subscribe", "subscriptions": [{"id": -1, "channelId": 1}]}), "is not"),
        (json.dumps({"op": "subscribe", "subscriptions": [1]}), "is not"),
        (
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [
                        {"id": i, "channelId": 1} for i in range(MAX_SUBSCRIPTIONS + 1)
                    ],
                }
            ),
            f"1..{MAX_SUBSCRIPTIONS}",
        ),
        (json.dumps({"op": "unsubscribe", "subscriptionIds": [1.5]}), "list of ints"),
        (json.dumps({"op": "unsubscribe", "subscriptionIds": 3}), "list of ints"),
    ],
)
def test_anything_else_is_refused_naming_why(message, why):
    reason = refusal(message)
    assert reason is not None and why in reason, reason
