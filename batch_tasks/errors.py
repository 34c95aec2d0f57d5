"""Errors of the task layer (the packages that use it wrap them in their own hierarchy)."""

from __future__ import annotations


class TaskError(RuntimeError):
    """The tasks could not be run: a bad option or an unreachable scheduler (the message says which)."""
