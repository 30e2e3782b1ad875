"""The acquire step: what one camera frame shows, whether the frames of one look show one steady marker,
and how many frames to look at (``look``). Markers are ``arpa.vision.Marker``s (pixels), largest first;
``config`` is the controller's ``ControllerConfig`` (its ``frames``, ``early_frames``, ``min_found_fraction``,
``max_spread_px`` and ``ambiguity_area_ratio``)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

VERDICTS = ("found", "none", "several", "unsteady")  # what ``acquisition`` may say


def sighting(markers, ambiguity_area_ratio: float) -> str:
    """What one frame shows, from its red blobs (``Marker``s, largest first as ``detect_markers`` gives them):
    "none"; "several" when the second largest has at least ambiguity_area_ratio times the largest's area
    (pixels: which one is the marker?); else "one" (a much smaller blob is a speck, not a second marker)."""
    if not markers:
        return "none"
    if len(markers) > 1 and markers[1].area >= ambiguity_area_ratio * markers[0].area:
        return "several"
    return "one"


def one_marker_centres(markers_per_frame, ambiguity_area_ratio: float) -> np.ndarray:
    """(k, 2) pixel centres (u, v) of the largest blob in each of the k frames whose sighting is "one"."""
    centres = [m[0].center for m in markers_per_frame if sighting(m, ambiguity_area_ratio) == "one"]
    return np.array(centres, dtype=float).reshape(-1, 2)


def spread_px(centres) -> float:
    """How far a marker's centre (u, v) wandered over frames, in pixels: the larger standard deviation of the
    u and the v values (numpy's, over all k frames)."""
    return float(np.max(np.std(np.asarray(centres, dtype=float).reshape(-1, 2), axis=0)))


def drift_spread_px(max_spread_px: float, k: int, n: int) -> float:
    """The spread (px) that k frames show of a marker drifting at the speed that shows max_spread_px over n
    frames: the standard deviation of k equally spaced positions is their step times sqrt((k^2 - 1) / 12).
    So judging the first k frames at this spread lets no faster drift through than judging all n."""
    return max_spread_px * math.sqrt((k * k - 1) / (n * n - 1)) if n > 1 else max_spread_px


def acquisition(markers_per_frame, config) -> str:
    """The acquire step's verdict on its frames (per frame, its red blobs, largest first; see ``sighting``):
    "several" when the frames that are not ambiguous are fewer than config.min_found_fraction of all,
    "none" when the frames that show one marker are fewer than that share, "unsteady" when its centres'
    ``spread_px`` is over config.max_spread_px, else "found"."""
    n = len(markers_per_frame)
    if n == 0:
        raise ValueError("acquisition needs at least one frame (ControllerConfig.frames >= 1)")
    seen = [sighting(markers, config.ambiguity_area_ratio) for markers in markers_per_frame]
    if (n - seen.count("several")) / n < config.min_found_fraction:
        return "several"
    if seen.count("one") / n < config.min_found_fraction:
        return "none"
    if spread_px(one_marker_centres(markers_per_frame, config.ambiguity_area_ratio)) > config.max_spread_px:
        return "unsteady"
    return "found"


def refusal(verdict: str, markers_per_frame, config) -> str:
    """What the user is told when the acquire step's verdict is not "found"."""
    n, ratio = len(markers_per_frame), config.ambiguity_area_ratio
    seen = [sighting(markers, ratio) for markers in markers_per_frame]
    if verdict == "several":
        return (
            f"several markers of similar size in {seen.count('several')} of {n} frames: "
            "leave exactly one on the table"
        )
    if verdict == "none":
        return (
            f"no marker: seen in {seen.count('one')} of {n} frames; "
            "place a red marker where the camera sees it"
        )
    if verdict == "unsteady":
        spread = spread_px(one_marker_centres(markers_per_frame, ratio))
        return f"the marker is not steady ({spread:.1f} px spread over {n} frames): let it lie still"
    raise ValueError(f"an acquisition verdict is one of {VERDICTS}, not {verdict!r}")


@dataclass
class Look:
    """The acquire step's frames, their markers (per frame), the verdict on them, and the wall time (s)
    spent waiting for the frames."""

    frames: list
    markers: list
    verdict: str
    capture_s: float


def early_round(config) -> tuple[int, object]:
    """How many frames the early round reads, and the config it judges them by: every one shows the marker
    alone (min_found_fraction 1), within ``drift_spread_px``. With fewer than 2 early frames, or as many as
    config.frames, there is no early round: (config.frames, config)."""
    if not 2 <= config.early_frames < config.frames:
        return config.frames, config
    spread = drift_spread_px(config.max_spread_px, config.early_frames, config.frames)
    return config.early_frames, replace(config, min_found_fraction=1.0, max_spread_px=spread)


def look(read, detect, judge, config) -> Look:
    """Read the early round's frames (``early_round``; read() -> image; detect(image) -> markers) and judge
    them (judge(markers_per_frame, config) -> verdict, e.g. ``acquisition``); unless that says "found", read
    the rest of config.frames and judge them all by config's own rules."""
    early, strict = early_round(config)
    frames, markers, capture_s = [], [], 0.0
    for n, rules in ((early, strict), (config.frames - early, config)):
        for _ in range(n):
            t = time.perf_counter()
            frames.append(read())
            capture_s += time.perf_counter() - t
            markers.append(detect(frames[-1]))
        verdict = judge(list(markers), rules)  # a copy: the judge may keep it or change it
        if verdict not in VERDICTS:
            raise ValueError(f"an acquisition verdict is one of {VERDICTS}, not {verdict!r}")
        if verdict == "found" or len(frames) == config.frames:
            break
    return Look(frames, markers, verdict, capture_s)
