"""Fault-injection harness: every test injects one fault and records how legged_lab answered it.

The answer falls in one of :data:`CATEGORIES`. A test calls one of the ``fault`` fixture's methods,
which both records the category on the test's report and fails the test for the last three:

- ``clear_error``: the run stopped with an error that names the file or key and what was expected;
- ``recovered``: the run went on along a documented path (a fallback, a warning naming what was
  dropped) and the result is right;
- ``traceback``: an exception escaped from inside instead of a clear error;
- ``silent_wrong``: the run finished and its result is wrong, with nothing said;
- ``data_lost``: something the user made or gave is gone or overwritten.

``FAULTS_REPORT=PATH pytest tests/faults`` writes the per-case categories and their counts to PATH
(``experiments/faults/run.py`` does this); the counts are gathered on the xdist controller from the
reports' ``user_properties``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from fault_cli import run_cli

CATEGORIES = ("clear_error", "recovered", "traceback", "silent_wrong", "data_lost")
BAD = CATEGORIES[2:]
REPO = Path(__file__).resolve().parents[2]

# Errors legged_lab raises on purpose; anything else escaping a call is a traceback.
_CLEAR_ERROR_TYPES: tuple[type[BaseException], ...] = ()


def clear_error_types() -> tuple[type[BaseException], ...]:
    """The exception classes that count as a clear error (imported lazily: tools need not be loaded)."""
    global _CLEAR_ERROR_TYPES
    if not _CLEAR_ERROR_TYPES:
        from legged_lab.config import ConfigError
        from legged_lab.effects.catalogue import CalibrationError
        from legged_lab.io.recording.errors import RecordingError
        from tools.calibrate.diagnose import InputError
        from tools.calibrate.replay import ReplayError
        _CLEAR_ERROR_TYPES = (ConfigError, CalibrationError, RecordingError, InputError, ReplayError)
    return _CLEAR_ERROR_TYPES


class Fault:
    """Records one test's outcome; see the module docstring for the categories."""

    def __init__(self, node: pytest.Item):
        self._node = node

    def record(self, category: str, detail: str = "") -> None:
        assert category in CATEGORIES, category
        self._node.user_properties.append(("fault_outcome", category))
        self._node.user_properties.append(("fault_detail", detail[:300]))
        if category in BAD:
            pytest.fail(f"{category}: {detail}")

    def tally(self, counts: dict[str, int]) -> None:
        """Per-input outcomes of a test that tries many inputs (the fuzzer), summed in the report."""
        self._node.user_properties.append(("fault_tally", dict(counts)))

    def check(self, ok: bool, bad_category: str, detail: str, good_category: str = "recovered") -> None:
        """Record ``good_category`` when ``ok``, else ``bad_category`` (and fail)."""
        self.record(good_category if ok else bad_category, detail)

    def expect_error(self, call, *needles: str, types: tuple[type[BaseException], ...] | None = None):
        """Run ``call()``; it must raise one of ``types`` (default: legged_lab's own errors) whose
        message holds every needle (case-insensitive). Returns the exception."""
        types = types or clear_error_types()
        try:
            result = call()
        except types as e:
            self._check_message(str(e), needles)
            return e
        except Exception as e:  # noqa: BLE001 - the point is to classify what escaped
            self.record("traceback", f"{type(e).__name__}: {e}")
        self.record("silent_wrong", f"accepted, returned {result!r:.200}")

    def expect_cli_error(self, main, argv: list[str], *needles: str) -> str:
        """Run a CLI's ``main(argv)`` in-process: it must return (or exit with) a nonzero code and
        print an ``error:`` line holding every needle to stderr. Returns that stderr."""
        code, text, escaped = run_cli(main, argv)
        if escaped is not None:
            self.record("traceback", f"{type(escaped).__name__}: {escaped}")
        if "Traceback" in text:
            self.record("traceback", text[-300:])
        if code in (0, None):
            self.record("silent_wrong", f"exit 0 for {argv}")
        self._check_message(text, needles)
        return text

    def expect_subprocess_error(self, args: list[str], *needles: str, timeout: float = 300, **kw) -> str:
        """Run ``python ARGS`` from the repo root: nonzero exit, no traceback, every needle in stderr."""
        proc = subprocess.run([sys.executable, *args], cwd=kw.pop("cwd", REPO), capture_output=True, text=True,
                              timeout=timeout, **kw)
        if "Traceback" in proc.stderr:
            self.record("traceback", proc.stderr[-300:])
        if proc.returncode == 0:
            self.record("silent_wrong", f"exit 0 for {args}")
        self._check_message(proc.stderr, needles)
        return proc.stderr

    def _check_message(self, text: str, needles: tuple[str, ...]) -> None:
        missing = [n for n in needles if n.lower() not in text.lower()]
        # A message that misses what it must name misleads: counted as a silent wrong answer.
        self.record("silent_wrong" if missing else "clear_error",
                    f"message lacks {missing}: {text[-300:]}" if missing else text[-300:])


@pytest.fixture
def fault(request) -> Fault:
    return Fault(request.node)


def _outcome(report) -> tuple[str | None, str, dict]:
    props = dict(report.user_properties)
    return props.get("fault_outcome"), props.get("fault_detail", ""), props.get("fault_tally", {})


_CASES: dict[str, dict] = {}


def pytest_runtest_logreport(report):
    if report.when == "call" or (report.when == "setup" and report.failed):
        category, detail, tally = _outcome(report)
        if category is None:
            # A test that ends without recording: a crash before the fault fixture saw it.
            category = "traceback" if report.failed else None
        if category is not None:
            _CASES[report.nodeid] = {"category": category, "passed": report.passed, "detail": detail,
                                     **({"tally": tally} if tally else {})}


def pytest_sessionfinish(session):
    path = os.environ.get("FAULTS_REPORT")
    if not path or hasattr(session.config, "workerinput"):
        return
    counts = Counter(case["category"] for case in _CASES.values())
    tallies = Counter()
    for case in _CASES.values():
        tallies.update(case.get("tally", {}))
    Path(path).write_text(json.dumps({
        "counts": {c: counts.get(c, 0) for c in CATEGORIES},
        "tallies": dict(sorted(tallies.items())),
        "cases": dict(sorted(_CASES.items())),
    }, indent=1) + "\n")

