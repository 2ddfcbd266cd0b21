"""How the CLI shows a bt_nav error: one plain line per problem on stderr, never a traceback."""

from __future__ import annotations

import sys

from bt_nav.errors import BtNavError, FileLoadError


def report_error(error: BtNavError) -> None:
    """Print a bt_nav error as one line per problem on stderr (file:line:col lines for file errors)."""
    if isinstance(error, FileLoadError):
        for problem in error.problems:
            print(str(problem), file=sys.stderr)
    else:
        print(f"error: {error}", file=sys.stderr)
