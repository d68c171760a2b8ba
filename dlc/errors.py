"""Error classes a user can cause. Every message names the file or setting to fix."""

from __future__ import annotations

from pathlib import Path


class DlcError(Exception):
    """Base class of every error dlc raises on purpose."""


class DataError(DlcError):
    """A data file or folder is missing or malformed.

    The message always starts with the offending path, followed by what is wrong.
    """

    def __init__(self, path: str | Path, problem: str):
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class ConfigError(DlcError):
    """A configuration value or override is invalid."""
