"""Exception classes; the CLI alone turns them into a one-line message and an exit code."""


class GranscalpError(Exception):
    """Base class of every error granscalp reports to a user."""


class ConfigError(GranscalpError, ValueError):
    """A configuration value or command-line option is invalid.

    The message names the key path, what was expected and what was found.
    """


class EngineError(GranscalpError, RuntimeError):
    """The YADE engine is missing, or a run's engine process failed."""


class CampaignError(GranscalpError, RuntimeError):
    """A campaign folder is missing, locked or inconsistent."""
