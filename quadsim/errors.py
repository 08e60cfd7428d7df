"""Errors that the command line reports as one line and exit code 2 (bad input), never as a traceback."""

from __future__ import annotations


class UserError(Exception):
    """Bad input from the user: a file, a key or a command-line value. The message is one line."""
