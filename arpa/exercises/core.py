"""The exercise checker every lesson uses: run a student's answer against the package's tested version.

A check is a function decorated with ``@exercise(lesson, name, answer=...)``. Called from a lesson as
``check(student_function)``, it

* says "not yet" (and does not raise) while the answer is still the stub (``raise NotImplementedError``,
  ``...`` or ``None``),
* runs the check body, which raises ``Wrong("kind of mistake")`` on the first wrong answer; the message
  names the kind of mistake and never the expected value,
* shows the student's own traceback (without the checker's frames) when the student's code raises,
* prints one line of feedback and returns True or False, and
* appends ``{"lesson": ..., "exercise": ..., "passed": ...}`` as one JSON line to the file named by the
  environment variable ``ARPA_EXERCISE_REPORT`` when it is set (the teacher's grading and CI read it).

``EXERCISES`` lists every registered check: (lesson, name) -> Exercise, for ``arpa.exercises.grade``.
"""

from __future__ import annotations

import json
import math
import os
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPORT_VARIABLE = "ARPA_EXERCISE_REPORT"
_HERE = str(Path(__file__).resolve().parent)


class Wrong(Exception):
    """Raised by a check body: the student's answer is wrong; the message says how, never what is right."""


class NotYet(Exception):
    """The answer is still the stub the student was given."""


class StudentError(Exception):
    """The student's code raised; ``original`` is the exception it raised, ``case`` what the test case was
    (a phrase, no values; None when the check does not say)."""

    def __init__(self, original: BaseException, case: str | None = None):
        super().__init__(str(original))
        self.original, self.case = original, case


@dataclass(frozen=True)
class Exercise:
    """One registered check. answer: the name the lesson gives the student's function or value;
    body(student) raises Wrong, NotYet or StudentError, or returns when the answer is right."""

    lesson: str
    name: str
    answer: str
    points: int
    body: Callable

    def __call__(self, student) -> Verdict:
        """Check the student's answer: print one line of feedback, report it, return the verdict."""
        passed, feedback = outcome(self.lesson, self.name, self.body, student)
        print(f"[{self.lesson} {self.name}] {feedback}", file=sys.stdout)
        _report(self.lesson, self.name, passed)
        return Verdict(passed)


@dataclass(frozen=True)
class Verdict:
    """What a check returns: true when the answer passed. A notebook shows nothing for it (the check has
    printed its feedback already)."""

    passed: bool

    def __bool__(self) -> bool:
        return self.passed

    def _ipython_display_(self) -> None:
        """Display nothing when a check is the last line of a cell."""


EXERCISES: dict[tuple[str, str], Exercise] = {}


def is_stub(value) -> bool:
    """True for the answers a student starts from: None and ``...``."""
    return value is None or value is Ellipsis


def call(fn, *args, **kwargs):
    """Call the student's function; its exceptions become StudentError, a stub result NotYet."""
    if not callable(fn):
        raise Wrong(f"expected a function, got {type(fn).__name__}: define it with `def` and pass its name")
    try:
        result = fn(*args, **kwargs)
    except NotImplementedError as exc:
        raise NotYet() from exc
    except Exception as exc:  # noqa: BLE001 - any error of the student's is reported, with their traceback
        raise StudentError(exc) from exc
    if result is Ellipsis:
        raise NotYet()
    if result is None:
        raise Wrong("your function returned None: return the result (printing it is not returning it)")
    if getattr(result, "dtype", None) in (np.float16, np.float32):
        raise Wrong("compute in float64: float32 keeps about 7 digits, too few for these checks")
    return result


def call_at(case: str, fn, *args):
    """``call``, saying in its error which test case (a phrase such as "a move to where the joints already
    are", never its values) the student's code raised at."""
    try:
        return call(fn, *args)
    except StudentError as err:
        raise StudentError(err.original, case) from err.original


def attempt(student, *args):
    """(result, None) from the student's function, or (None, exc) for the exception it raised: for checks
    where raising (e.g. ValueError on bad input) is the right answer. A stub is NotYet as with ``call``."""
    try:
        return call(student, *args), None
    except StudentError as err:
        return None, err.original


def as_array(value, shape, what: str) -> np.ndarray:
    """The student's result as a float array of the given shape, or Wrong saying what came back instead."""
    if isinstance(value, (str, bytes)) or np.asarray(value).dtype.kind in "USO" and not _numbers(value):
        raise Wrong(f"{what} should be numbers, got {type(value).__name__}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise Wrong(f"{what} should be numbers, got {type(value).__name__}") from exc
    if arr.shape != tuple(shape):
        raise Wrong(f"{what} should have shape {tuple(shape)}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise Wrong(f"{what} contains NaN or infinite values")
    return arr


def _numbers(value) -> bool:
    """True when an object array (e.g. a list mixing ints and numpy floats) holds only numbers."""
    return all(
        isinstance(v, (int, float, np.number)) and not isinstance(v, bool)
        for v in np.asarray(value, dtype=object).ravel()
    )


def close(got, expected, atol: float) -> bool:
    """True when got and expected (same shapes) agree within atol everywhere."""
    return bool(np.all(np.abs(np.asarray(got, dtype=float) - np.asarray(expected, dtype=float)) <= atol))


def rng_for(lesson: str, name: str) -> np.random.Generator:
    """The seeded generator of one check: the same random cases on every run and machine."""
    return np.random.default_rng(sum(map(ord, f"{lesson}/{name}")))


def _student_traceback(exc: BaseException) -> str:
    """The traceback of the student's exception with the checker's own frames left out."""
    te = traceback.TracebackException.from_exception(exc)
    te.stack = traceback.StackSummary.from_list([f for f in te.stack if not f.filename.startswith(_HERE)])
    return "".join(te.format())


def _report(lesson: str, name: str, passed: bool) -> None:
    path = os.environ.get(REPORT_VARIABLE)
    if not path:
        return
    with open(path, "a", encoding="utf-8") as f:
        f.write(json.dumps({"lesson": lesson, "exercise": name, "passed": passed}) + "\n")


def outcome(lesson: str, name: str, body: Callable, student) -> tuple[bool, str]:
    """Run one check body on the student's answer: (passed, feedback line). Never raises for the student."""
    if is_stub(student):
        return False, "not yet: this exercise is still the stub"
    try:
        body(student)
    except NotYet:
        return False, "not yet: the function still raises NotImplementedError"
    except StudentError as err:
        error = err.original
        at = f" at a test case: {err.case}" if err.case else ""
        return False, f"your code raised {type(error).__name__}{at}: {error}\n" + _student_traceback(error)
    except Wrong as wrong:
        return False, f"not yet: {wrong}"
    except Exception as exc:  # noqa: BLE001 - an answer of a shape the check cannot read
        return False, (
            f"not yet: your answer could not be checked ({type(exc).__name__}: {exc}); "
            "return the kind of value the exercise asks for"
        )
    return True, "correct"


def exercise(lesson: str, name: str, answer: str, points: int = 1):
    """Register a check body ``body(student)`` as exercise ``name`` of ``lesson``.

    See the module docstring.
    """

    def register(body) -> Exercise:
        ex = Exercise(lesson, name, answer, points, body)
        EXERCISES[(lesson, name)] = ex
        return ex

    return register


def wrong_at(cases, good, what: str) -> str:
    """A feedback phrase for a check that is right at some cases and wrong at others (no values shown)."""
    n_good = int(sum(good))
    if n_good == 0:
        return f"{what}: wrong at every test case"
    return f"{what}: right at {n_good} of {len(cases)} test cases, wrong at the others"


def explained(mistakes, cases, results, agrees) -> str | None:
    """The message of the first mistake (model, message) whose model(*case) explains the student's result
    in every case, agrees(result, model's value), or None when no single mistake explains them all."""
    for model, message in mistakes:
        if all(agrees(got, model(*case)) for case, got in zip(cases, results, strict=True)):
            return message
    return None


def degrees_mixup(got, expected) -> bool:
    """True when got looks like expected converted between degrees and radians."""
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    scale = 180.0 / math.pi
    return close(got, expected * scale, 1e-6 * scale) or close(got * scale, expected, 1e-6 * scale)
