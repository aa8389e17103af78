"""Typed errors.  The library raises; only the CLI and the real-time loop decide what to do."""


class CourseKeeperError(Exception):
    """Base class of every error raised on purpose by coursekeeper."""


class ConfigError(CourseKeeperError, ValueError):
    """A configuration value, file field or CLI flag is out of its accepted range.

    The message names the source (file and field, or flag), the value and what is accepted.
    """


class DesignError(CourseKeeperError, ValueError):
    """A controller or observer design is impossible (not stabilisable, singular, ill-posed)."""


class DataError(CourseKeeperError, ValueError):
    """Input data (a CSV log, trial table, NMEA sentence) cannot be used; says where and why."""


class DivergedError(CourseKeeperError, ArithmeticError):
    """A run's state left the finite numbers (an unstable loop or model): says when and why."""
