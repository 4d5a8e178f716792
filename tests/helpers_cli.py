"""Shared assertion of the CLI's promise for bad input: one line, a fix, no traceback."""
from gdem_fracture.errors import EXIT_INPUT_ERROR


def one_line(outcome, expect, code=EXIT_INPUT_ERROR):
    """The single ``gdem: error: ... Fix: ...`` line of ``outcome`` (exit ``code``), containing ``expect``."""
    lines = outcome.stderr.strip().splitlines()
    assert outcome.code == code, outcome.stderr
    assert len(lines) == 1 and "Traceback" not in outcome.stderr, outcome.stderr
    assert lines[0].startswith("gdem: error: ") and "Fix: " in lines[0]
    assert expect in lines[0], lines[0]
    return lines[0]
