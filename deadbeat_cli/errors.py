"""User-facing errors: one line, exit code 2, never a traceback."""

from __future__ import annotations


class UserError(Exception):
    """A mistake in the user's input (config, flag, file). Printed as one line; exit code 2."""

    exit_code = 2


class ConfigError(UserError):
    """A config value outside what is allowed; the message names the field path."""


class DataFileError(UserError):
    """A dataset or model file that is missing, corrupted, foreign or incompatible."""


class NoFixedPointError(UserError):
    """No periodic gait exists for the requested controls (exit code 3)."""

    exit_code = 3
