"""Checks of lesson 08 (the full loop): the acquire step's two decisions and the state machine's transitions.

Each check tries the student's function on seeded random inputs and edge cases against the package's tested
version (``arpa.controller``), then on the twin: on its camera's frames, and inside the real ``Controller``
(through its ``acquisition=`` and ``transition=`` seams) in scenes with no marker, two markers, an unsteady
marker, a marker out of reach, a marker moved during the approach and a camera that fails. The scenes and the
checks' own twin are in ``arpa.exercises.twin_scenes``.
"""

from __future__ import annotations

import math

import numpy as np

from arpa import controller as tested
from arpa.acquire import early_round
from arpa.controller import ControllerConfig, Event, State
from arpa.exercises.core import Wrong, call, exercise, rng_for
from arpa.exercises.twin_scenes import Outcome, recording, run_cycle_in, twin_frames
from arpa.vision import Marker

VERDICTS = ("found", "none", "several", "unsteady")
FAIR_SHARES = {5: (0.6, 0.8), 6: (0.5, 0.75), 8: (0.5, 0.75), 10: (0.6, 0.8)}  # k / n < f iff k < f * n


def blob(area: float, center=(320.0, 240.0)) -> Marker:
    """A detected red blob of `area` pixels centred at `center` (u, v pixels), otherwise a plausible disc."""
    r = math.sqrt(area / math.pi)
    bbox = (int(center[0] - r), int(center[1] - r), int(2 * r) + 1, int(2 * r) + 1)
    return Marker((float(center[0]), float(center[1])), float(area), 0.9, (0.0, 220.0, 200.0), bbox)


# -- exercise 8.1: what one frame shows ----------------------------------------------------------------
SIGHTING_HINTS = {
    "empty": "a frame without any red blob shows no marker",
    "single": "a frame with exactly one red blob shows one marker",
    "speck": "a second blob smaller than ambiguity_area_ratio times the largest is a speck, not a second "
    "marker: the frame still shows one marker (compare areas, not the number of blobs)",
    "similar": "a second blob at least ambiguity_area_ratio times as large as the largest makes the frame "
    "ambiguous: which of the two would be the marker?",
    "at ratio": "exactly at ambiguity_area_ratio the second blob counts as similar ('at least', >=)",
    "three": "the list is sorted largest first: compare the second largest blob, markers[1], with the "
    "largest, markers[0] (not the smallest, nor the sum of the others)",
}
SCENE_KIND = {
    "no marker": "empty",
    "one marker": "single",
    "a speck beside the marker": "speck",
    "two markers": "similar",
}


def sighting_cases(rng: np.random.Generator) -> list[tuple[str, list[Marker], float]]:
    """(kind, blobs largest first, ratio): 16 random cases of four kinds, then the exact edges. A case of
    kind "three" has a similar second blob and a speck, or two specks that add up to more than the ratio."""
    cases = []
    for i in range(16):
        kind = ("speck", "similar", "three", "single")[i % 4]
        ratio, big = rng.uniform(0.3, 0.8), rng.uniform(80, 600)
        similar, speck = rng.uniform(ratio + 0.05, 1.0), rng.uniform(0.05, ratio - 0.05)
        shares = {
            "speck": [speck],
            "similar": [similar],
            "single": [],
            "three": [similar, 0.02] if i % 8 == 2 else [0.7 * ratio, 0.6 * ratio],
        }[kind]
        cases.append((kind, [blob(big)] + [blob(big * share) for share in shares], ratio))
    cases += [
        ("empty", [], 0.5),
        ("at ratio", [blob(200), blob(100)], 0.5),
        ("at ratio", [blob(400), blob(100), blob(30)], 0.25),
        ("speck", [blob(200), blob(99)], 0.5),
    ]
    return cases


@exercise("08", "sighting", answer="sighting")
def sighting(student):
    """student(markers, ambiguity_area_ratio) -> "none" | "one" | "several", as arpa.controller.sighting."""
    for kind, blobs, ratio in sighting_cases(rng_for("08", "sighting")):
        got = call(student, list(blobs), ratio)
        if got not in ("none", "one", "several"):
            raise Wrong(f"return one of the strings 'none', 'one' or 'several', got a {type(got).__name__}")
        if got != tested.sighting(blobs, ratio):
            raise Wrong(SIGHTING_HINTS[kind])
    for scene, blobs in twin_frames():
        if call(student, list(blobs), 0.5) != tested.sighting(blobs, 0.5):
            raise Wrong(f"on the twin camera's frame with {scene}: {SIGHTING_HINTS[SCENE_KIND[scene]]}")


# -- exercise 8.2: the acquire step's verdict --------------------------------------------------------
ACQUISITION_HINTS = {
    "steady": "a marker seen alone and steady in every frame is what the acquire step is looking for",
    "speck": "frames with the marker and a much smaller red speck show one marker: judge each frame by its "
    "sighting (exercise 8.1), not by its number of blobs",
    "missing": "what counts is the share of frames that show one marker: enough from exactly "
    "config.min_found_fraction of the frames on (at least), too few below it",
    "ambiguous": "refuse for ambiguity only when the frames that are not ambiguous are fewer than the "
    "required share of all frames (the marker then cannot reach it); otherwise judge the frames "
    "that show one marker, as if the ambiguous ones showed no marker",
    "wobbly": "the spread is the larger of the two standard deviations, of u and of v (np.std, over the "
    "frames that show one marker, of the largest blob's centre), and only a spread above "
    "config.max_spread_px is too much",
}
EDGE_HINTS = {  # the edge cases' own kinds (acquisition_cases)
    "v only": "the marker wandered along v only: the spread is the larger of the standard deviations of u "
    "and of v, so v counts as much as u",
    "at the limit": "a spread exactly at config.max_spread_px is still steady: only more than that is too "
    "much",
    "early": "judge the frames you are given by config as it is: for its first three frames the controller "
    "passes a config whose max_spread_px it has already scaled (do not scale it again)",
}
HINTS = {**ACQUISITION_HINTS, **EDGE_HINTS}


def wobbling_centres(rng, n: int, spread: float, base=(320.0, 240.0)) -> np.ndarray:
    """n centres (u, v) pixels whose standard deviations are exactly `spread` along one axis (u or v, at
    random) and 0.9 * spread along the other."""
    xy = rng.normal(size=(n, 2))
    xy = (xy - xy.mean(axis=0)) / xy.std(axis=0) * rng.permutation([spread, 0.9 * spread])
    return xy + base


def acquisition_case(rng, kind: str, i: int) -> tuple[list[list[Marker]], ControllerConfig]:
    """Frames (each a list of blobs) and a config that test one aspect of the verdict (the kind); i picks
    the side of the limit: one frame short of the share, just enough or more; a spread below or above it."""
    n, area = int(rng.choice(list(FAIR_SHARES))), 250.0
    f, limit, ratio = float(rng.choice(FAIR_SHARES[n])), rng.uniform(1.5, 3), rng.uniform(0.4, 0.6)
    config = ControllerConfig(frames=n, min_found_fraction=f, max_spread_px=limit, ambiguity_area_ratio=ratio)
    need = math.ceil(f * n)
    one = [[blob(area, c)] for c in wobbling_centres(rng, n, 0.1 * limit)]
    two = [[blob(area), blob(area * rng.uniform(ratio + 0.05, 1.0), (200.0, 100.0))] for _ in range(n)]
    if kind == "speck":
        return [[m[0], blob(area * 0.1, (100.0, 400.0))] for m in one], config
    if kind == "missing":
        k = need - 1 + i % 3
        return one[:k] + [[] for _ in range(n - k)], config
    if kind == "ambiguous":
        a = max(1, n - need + i % 3)
        return two[:a] + one[a:], config
    if kind == "wobbly":
        spread = limit * (0.8, 0.95, 1.05, 1.25)[i % 4]
        return [[blob(area, c)] for c in wobbling_centres(rng, n, spread)], config
    return one, config


def acquisition_cases(rng) -> list[tuple[str, list[list[Marker]], ControllerConfig]]:
    """Four random cases of each kind, then edges: a spread along v only, one at the limit, the controller's
    early round (each with a hint of its own: a mistake the random cases let through), one frame, every
    frame ambiguous, one ambiguous frame."""
    default, one, two = ControllerConfig(), [blob(250)], [blob(250), blob(200, (200.0, 100.0))]
    cases = [(kind, *acquisition_case(rng, kind, i)) for kind in ACQUISITION_HINTS for i in range(4)]
    frames = ControllerConfig(frames=6)  # a spread along v only; a spread exactly at the limit (not above it)
    for kind, dv in (("v only", 1.2 * frames.max_spread_px), ("at the limit", frames.max_spread_px)):
        cases.append((kind, [[blob(250, (320.0, 240.0 + dv * (-1) ** k))] for k in range(6)], frames))
    # the controller's early round: 3 of 5 frames at the spread it scaled (1.15 px), a drift of 1.0 px
    n, early = early_round(default)
    cases.append(("early", [[blob(250, (320.0 + 1.22 * k, 240.0))] for k in range(n)], early))
    cases += [
        ("steady", [one], ControllerConfig(frames=1)),
        ("missing", [[]], ControllerConfig(frames=1)),
        ("ambiguous", [two] * 5, default),
        ("ambiguous", [two] + [one] * 4, default),
        ("ambiguous", [two] + [one] * 3 + [[]], default),
        ("missing", [one] * 4 + [[]], default),
    ]
    far = [blob(250, (100.0, 100.0)), blob(240, (500.0, 400.0))]  # an ambiguous frame's blobs are no centre
    cases.append(("ambiguous", [far] + [one] * 5, frames))
    return cases


def check_verdict(got, frames, config, hint: str) -> None:
    """Wrong(hint) unless got, the student's verdict on these frames, is the package's."""
    if got not in VERDICTS:
        raise Wrong(
            f"return one of the strings 'found', 'none', 'several' or 'unsteady', got a {type(got).__name__}"
        )
    if got != tested.acquisition(frames, config):
        raise Wrong(hint)


@exercise("08", "acquisition", answer="acquisition")
def acquisition(student):
    """student(markers_per_frame, config) -> one of VERDICTS, as arpa.controller.acquisition."""
    for kind, frames, config in acquisition_cases(rng_for("08", "acquisition")):
        got = call(student, [list(m) for m in frames], config)
        check_verdict(got, frames, config, HINTS[kind])
    for scene, kind in (
        ("one marker", "steady"),
        ("no marker", "missing"),
        ("two markers", "ambiguous"),
        ("an unsteady marker", "wobbly"),
    ):
        calls = []
        run_cycle_in(scene, acquisition=recording(student, calls))
        for frames, config, got in calls:
            check_verdict(
                got, frames, config, f"in the controller on the twin, with {scene}: {ACQUISITION_HINTS[kind]}"
            )


# -- exercise 8.3: the state machine -------------------------------------------------------------------
HAPPY = {
    State.IDLE: "the ready signal starts a cycle by looking at the table through the camera",
    State.ACQUIRE: "once one steady marker is seen, the next step works out the joint angles and checks "
    "the path, before anything moves",
    State.PLAN: "a safe plan is carried out in two moves, and the first goes to a pose above the marker",
    State.APPROACH: "above the marker, with the marker still where it was, the pointer goes down to it",
    State.TOUCH: "at the marker the arm stays a moment before it leaves",
    State.DWELL: "after the pause at the marker the arm goes back home",
    State.RETURN: "at home the cycle is over: one touch per ready signal",
}
STILL = "a refusal before the arm has moved leaves nothing to undo: the cycle ends there, the arm where it is"
MOVED = "the marker moved while the arm was above the table: bring the arm home the checked way first"
FAILED = "after a failure the arm may be anywhere, even at the marker: stop it, bring it home the checked way"
HOLD = "a failure on the way home: do not try again and again; end the cycle, the arm holds where it is"


def transition_hint(state: State, event: Event) -> str:
    """What the transition from `state` on `event` has to respect (it never names the next state)."""
    if event is Event.FAILED:
        return HOLD if state is State.RETURN else FAILED
    if event is Event.REFUSED:
        return MOVED if state is State.APPROACH else STILL
    return HAPPY[state]


def check_transition(state: State, event: Event, got, where: str = "") -> None:
    """Wrong, saying what the transition has to respect, unless got is the tested next state."""
    if not isinstance(got, State):
        raise Wrong(f"return a member of State (from arpa.controller import State), not {type(got).__name__}")
    if got is not tested.next_state(state, event):
        raise Wrong(
            f"{where}after {state.value} ended with '{event.value}' your function went to "
            f"{got.value}: {transition_hint(state, event)}"
        )


@exercise("08", "next_state", answer="next_state")
def next_state(student):
    """student(state, event) -> the next State, as arpa.controller.next_state: on the twin, then all pairs."""
    check_transition(State.IDLE, Event.READY, call(student, State.IDLE, Event.READY))
    for scene in (
        "one marker",
        "no marker",
        "two markers",
        "a marker out of reach",
        "a marker moved",
        "a camera that fails above the marker",
    ):
        calls = []
        got = run_cycle_in(scene, transition=recording(student, calls))
        for state, event, answer in calls:
            if answer is not tested.next_state(state, event):
                what = consequence(got, run_cycle_in(scene))
                check_transition(state, event, answer, f"on the twin with {scene}: {what}; ")
    pairs = list(tested.TRANSITIONS) * 2  # twice, in a random order: the answer depends on nothing else
    for i in rng_for("08", "next_state").permutation(len(pairs)):
        check_transition(*pairs[i], call(student, *pairs[i]))


def consequence(got: Outcome, want: Outcome) -> str:
    """What the student's cycle did wrong, seen from outside (never the expected states)."""
    if got.endless:
        return "the cycle never ended; the controller gave up and brought the arm home"
    if got.moved and not want.moved:
        return "the arm moved when it should have stayed where it was"
    if not got.at_home:
        return "the cycle ended with the arm away from home"
    if got.ok != want.ok:
        return (
            "the cycle reported success when it should have refused"
            if got.ok
            else "the cycle did not succeed although nothing was in its way"
        )
    return "the cycle took other steps than it should"
