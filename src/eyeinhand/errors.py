"""The package's exception family: every error raised on purpose by eyeinhand derives from EyeInHandError."""


class EyeInHandError(Exception):
    """Base class of eyeinhand's errors. The message is one line meant for the user."""


class ConfigError(EyeInHandError, ValueError):
    """A parameter or configuration file is missing, of the wrong type or out of range."""


class InputError(EyeInHandError, ValueError):
    """Data handed to the core (an image, a feature, a message) is unusable."""
