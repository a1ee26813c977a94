"""QoS profiles: rosbag2 serialization and the recorder/player adaptations."""
from __future__ import annotations

import pytest

from nurbs_cnc.bag.qos import (INFINITE_NS, QosProfile, adapt_offer_to_recorded,
                               adapt_request_to_offers, profiles_from_yaml, profiles_to_yaml)
from nurbs_cnc.core.errors import InputError

RELIABLE = QosProfile(history="unknown", depth=0)
BEST_EFFORT = QosProfile(history="unknown", depth=0, reliability="best_effort")
LATCHED = QosProfile(history="unknown", depth=0, durability="transient_local")


def test_request_matches_every_offer():
    assert adapt_request_to_offers([RELIABLE, RELIABLE], 100).reliability == "reliable"
    assert adapt_request_to_offers([RELIABLE, BEST_EFFORT], 100).reliability == "best_effort"
    assert adapt_request_to_offers([LATCHED], 100).durability == "transient_local"
    assert adapt_request_to_offers([LATCHED, RELIABLE], 100).durability == "volatile"
    request = adapt_request_to_offers([QosProfile(depth=5000)], 100)
    assert (request.history, request.depth) == ("keep_last", 5000)
    assert adapt_request_to_offers([], 7) == QosProfile(depth=7)


def test_offer_repeats_consistent_recorded_offers():
    offer = adapt_offer_to_recorded([LATCHED, LATCHED], 10)
    assert (offer.reliability, offer.durability, offer.history, offer.depth) == (
        "reliable", "transient_local", "keep_last", 10)
    assert adapt_offer_to_recorded([BEST_EFFORT], 10).reliability == "best_effort"
    # publishers that disagree on a compatibility policy: the default offer
    assert adapt_offer_to_recorded([LATCHED, BEST_EFFORT], 10) == QosProfile(depth=10)
    # history and lifespan do not decide compatibility
    assert adapt_offer_to_recorded([RELIABLE, QosProfile(depth=3, lifespan_ns=5)], 10).reliability == "reliable"


def test_yaml_round_trip_and_rosbags_reads_it():
    from rosbags.rosbag2.metadata import parse_qos

    profiles = [LATCHED, QosProfile(deadline_ns=1_250_000_000, liveliness="manual_by_topic")]
    text = profiles_to_yaml(profiles)
    assert profiles_from_yaml(text) == profiles
    theirs = parse_qos(text)
    assert [q.durability.name for q in theirs] == ["TRANSIENT_LOCAL", "VOLATILE"]
    assert (theirs[1].deadline.sec, theirs[1].deadline.nsec) == (1, 250_000_000)
    assert theirs[1].liveliness.name == "MANUAL_BY_TOPIC"
    assert profiles_to_yaml([]) == "" and profiles_from_yaml("") == []


def test_infinite_durations():
    item = QosProfile().to_dict()
    assert item["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert QosProfile.from_dict(item).deadline_ns == INFINITE_NS


@pytest.mark.parametrize("field, value, message", [
    ("reliability", "sometimes", "reliability must be one of"),
    ("durability", 7, "durability value 7 is not an rmw enum"),
    ("deadline", 5, "deadline must be a mapping"),
])
def test_bad_profiles_name_the_policy(field, value, message):
    item = QosProfile().to_dict()
    item[field] = value
    with pytest.raises(InputError, match=message):
        QosProfile.from_dict(item)


def test_missing_policy_is_named():
    item = QosProfile().to_dict()
    del item["liveliness"]
    with pytest.raises(InputError, match="liveliness"):
        QosProfile.from_dict(item)
