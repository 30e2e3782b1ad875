"""Lesson 08's checks: the tested answers pass; plausible wrong ones are rejected with the kind of mistake
named, on random frames and inside the real controller on the twin; no check prints what was expected."""

import dataclasses

import numpy as np
import pytest

from arpa import controller as tested
from arpa.acquire import drift_spread_px
from arpa.controller import Event, State
from arpa.exercises import lesson08 as check
from arpa.exercises.twin_scenes import twin_rig

VERDICT_LEAKS = ["'found'", "'none'", "'several'", "'unsteady'", "'one'"]


# -- 8.1 sighting -------------------------------------------------------------------------------------
def count_blobs(markers, ratio):
    return "none" if not markers else ("several" if len(markers) > 1 else "one")


def strictly_larger(markers, ratio):
    if not markers:
        return "none"
    return "several" if len(markers) > 1 and markers[1].area > ratio * markers[0].area else "one"


def against_the_smallest(markers, ratio):
    if not markers:
        return "none"
    return "several" if len(markers) > 1 and markers[-1].area >= ratio * markers[0].area else "one"


def sum_of_the_others(markers, ratio):
    if not markers:
        return "none"
    return "several" if sum(m.area for m in markers[1:]) >= ratio * markers[0].area else "one"


def test_sighting_accepts_the_tested_rule(judge):
    assert judge(check.sighting, tested.sighting)[0]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (count_blobs, "compare areas, not the number of blobs"),
        (strictly_larger, "exactly at ambiguity_area_ratio"),
        (against_the_smallest, "second largest blob"),
        (sum_of_the_others, "nor the sum of the others"),
        (
            lambda markers, ratio: (
                "several" if len(markers) > 1 and markers[1].area >= ratio * markers[0].area else "one"
            ),
            "without any red blob",
        ),
    ],
)
def test_sighting_rejects_wrong_rules(judge, wrong, kind):
    passed, printed = judge(check.sighting, wrong, leaks=VERDICT_LEAKS)
    assert not passed and kind in printed


def test_sighting_names_what_to_return(judge):
    passed, printed = judge(check.sighting, lambda markers, ratio: len(markers) == 1)
    assert not passed and "return one of the strings" in printed and "bool" in printed


# -- 8.2 acquisition ----------------------------------------------------------------------------------
def shares(markers_per_frame, config, sight=tested.sighting):
    n, ratio = len(markers_per_frame), config.ambiguity_area_ratio
    seen = [sight(m, ratio) for m in markers_per_frame]
    centres = np.array([m[0].center for m, s in zip(markers_per_frame, seen) if s == "one"]).reshape(-1, 2)
    return n, seen, centres


def verdict(several, none, spread, sight=tested.sighting):
    """An acquisition built from rules: several(n, seen, config), none(n, seen, config), spread(centres)."""

    def acquisition(markers_per_frame, config):
        n, seen, centres = shares(markers_per_frame, config, sight)
        if several(n, seen, config):
            return "several"
        if none(n, seen, config):
            return "none"
        return "unsteady" if len(centres) and spread(centres) > config.max_spread_px else "found"

    return acquisition


def right_several(n, seen, config):
    return (n - seen.count("several")) / n < config.min_found_fraction


def right_none(n, seen, config):
    return seen.count("one") / n < config.min_found_fraction


def right_spread(centres):
    return np.max(np.std(centres, axis=0))


def none_first(markers_per_frame, config):
    n, seen, _ = shares(markers_per_frame, config)
    if right_none(n, seen, config):
        return "none"
    return verdict(right_several, right_none, right_spread)(markers_per_frame, config)


def at_or_above_the_limit(markers_per_frame, config):
    """Right, except that a spread exactly at config.max_spread_px counts as too much."""
    n, seen, centres = shares(markers_per_frame, config)
    verdict_ = verdict(right_several, right_none, right_spread)(markers_per_frame, config)
    if verdict_ == "found" and len(centres) and right_spread(centres) >= config.max_spread_px:
        return "unsteady"
    return verdict_


def ambiguous_centres_too(markers_per_frame, config):
    """Right, except that the spread also counts the largest blob of the ambiguous frames."""
    verdict_ = verdict(right_several, right_none, right_spread)(markers_per_frame, config)
    centres = np.array([m[0].center for m in markers_per_frame if m]).reshape(-1, 2)
    if verdict_ == "found" and right_spread(centres) > config.max_spread_px:
        return "unsteady"
    return verdict_


def test_acquisition_accepts_the_tested_verdict(judge):
    assert judge(check.acquisition, tested.acquisition)[0]
    assert judge(check.acquisition, verdict(right_several, right_none, right_spread))[0]


def scaled_again(markers_per_frame, config):
    """Right on all the frames, but scaling the spread again when given fewer than config.frames."""
    if len(markers_per_frame) < config.frames:
        k, n = len(markers_per_frame), config.frames
        config = dataclasses.replace(config, max_spread_px=drift_spread_px(config.max_spread_px, k, n))
    return tested.acquisition(markers_per_frame, config)


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (none_first, "refuse for ambiguity only when"),
        (
            verdict(lambda n, seen, c: "several" in seen, right_none, right_spread),
            "refuse for ambiguity only",
        ),
        (
            verdict(
                right_several, lambda n, seen, c: seen.count("one") / n <= c.min_found_fraction, right_spread
            ),
            "from exactly config.min_found_fraction",
        ),
        (verdict(right_several, right_none, lambda c: np.max(np.std(c, axis=0, ddof=1))), "np.std"),
        (verdict(right_several, right_none, lambda c: np.max(np.ptp(c, axis=0))), "standard deviations"),
        (verdict(right_several, right_none, lambda c: np.hypot(*np.std(c, axis=0))), "the larger of the two"),
        (verdict(right_several, right_none, right_spread, sight=count_blobs), "not by its number of blobs"),
        (verdict(right_several, right_none, lambda c: np.std(c[:, 0])), "v counts as much as u"),
        (at_or_above_the_limit, "is still steady"),
        (scaled_again, "do not scale it again"),
        (ambiguous_centres_too, "as if the ambiguous ones showed no marker"),
    ],
)
def test_acquisition_rejects_wrong_verdicts(judge, wrong, kind):
    """Each wrong verdict gets the hint that names its mistake."""
    passed, printed = judge(check.acquisition, wrong, leaks=VERDICT_LEAKS)
    assert not passed and kind in printed


def test_acquisition_is_also_judged_inside_the_controller(judge):
    """A verdict right on every random case but wrong on the twin's frames is caught on the twin."""
    frames_seen = set()

    def right_except_on_rendered_frames(markers_per_frame, config):
        made_up = check.blob(1.0).mean_hsv  # the checks' random blobs all have this colour; rendered ones not
        rendered = any(m.mean_hsv != made_up for markers in markers_per_frame for m in markers)
        frames_seen.add(rendered)
        return "unsteady" if rendered else tested.acquisition(markers_per_frame, config)

    passed, printed = judge(check.acquisition, right_except_on_rendered_frames, leaks=VERDICT_LEAKS)
    assert not passed and "in the controller on the twin, with one marker" in printed
    assert frames_seen == {False, True}


# -- 8.3 next_state -----------------------------------------------------------------------------------
def changed(**rules):
    """The tested transitions with some changed: rules maps 'STATE_EVENT' to the State to go to."""

    def next_state(state, event):
        return rules.get(f"{state.name}_{event.name}", tested.next_state(state, event))

    return next_state


def refused_ends_the_cycle(state, event):
    return State.IDLE if event is Event.REFUSED else tested.next_state(state, event)


def failure_ends_the_cycle(state, event):
    return State.IDLE if event is Event.FAILED else tested.next_state(state, event)


def refused_goes_home(state, event):
    return State.RETURN if event is Event.REFUSED else tested.next_state(state, event)


def test_next_state_accepts_the_tested_transitions_and_a_rule_based_version(judge):
    assert judge(check.next_state, tested.next_state)[0]
    happy = [State.IDLE, State.ACQUIRE, State.PLAN, State.APPROACH, State.TOUCH, State.DWELL, State.RETURN]

    def by_rules(state, event):
        if event is Event.FAILED:
            return State.IDLE if state is State.RETURN else State.RETURN
        if event is Event.REFUSED:
            return State.RETURN if state is State.APPROACH else State.IDLE
        return happy[(happy.index(state) + 1) % len(happy)]

    assert judge(check.next_state, by_rules)[0]


@pytest.mark.parametrize(
    "wrong, kind, leak",
    [
        (
            refused_ends_the_cycle,
            "with a marker moved: the cycle ended with the arm away from home",
            "return",
        ),
        (
            failure_ends_the_cycle,
            "with a camera that fails above the marker: the cycle ended with the arm away",
            "return",
        ),
        (refused_goes_home, "with no marker: the cycle took other steps than it should", "idle"),
        (changed(TOUCH_ARRIVED=State.RETURN), "with one marker: the cycle did not succeed", "dwell"),
        (changed(RETURN_ARRIVED=State.ACQUIRE), "the cycle never ended", "idle"),
        (changed(RETURN_FAILED=State.RETURN), "do not try again and again", "idle"),
        (changed(APPROACH_ARRIVED=State.DWELL), "the pointer goes down to it", "touch"),
    ],
)
def test_next_state_rejects_wrong_transitions(judge, wrong, kind, leak):
    passed, printed = judge(check.next_state, wrong, leaks=[leak])
    assert not passed and kind in printed


def test_next_state_asks_for_states_and_shows_the_students_traceback(judge):
    passed, printed = judge(check.next_state, lambda state, event: tested.next_state(state, event).value)
    assert not passed and "return a member of State" in printed
    table = dict(tested.TRANSITIONS)
    del table[(State.APPROACH, Event.REFUSED)]

    def by_table(state, event):
        return table[(state, event)]

    passed, printed = judge(check.next_state, by_table)
    assert not passed and "KeyError" in printed and "by_table" in printed and "arpa/exercises" not in printed


def test_a_wrong_answer_does_not_spoil_the_next_checks_scenes(judge):
    judge(check.next_state, refused_ends_the_cycle)
    rig = twin_rig()
    assert check.run_cycle_in("one marker").ok
    assert np.allclose(rig.twin.positions(), rig.twin.model.home, atol=1e-3)
