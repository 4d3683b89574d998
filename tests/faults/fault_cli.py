"""Run a CLI's ``main(argv)`` in-process, as the fault tests do."""

from __future__ import annotations

import contextlib
import io


def run_cli(main, argv: list[str]) -> tuple[int | None, str, BaseException | None]:
    """``(exit code, stderr, escaped exception)``: the code ``main`` returned or exited with (None when an
    exception other than SystemExit escaped it), what it printed to stderr, and that exception."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(argv)
    except SystemExit as e:
        return e.code, err.getvalue(), None
    except Exception as e:  # noqa: BLE001 - the callers classify what escaped
        return None, err.getvalue(), e
    return code, err.getvalue(), None
