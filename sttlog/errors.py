"""Domain errors. The CLI turns each into a one-line message and exit code 2."""


class SttlogError(Exception):
    """Base class of every error sttlog reports to a user."""


class InputError(SttlogError, ValueError):
    """An argument or input value is invalid; the message says which and what to do."""


class LogError(SttlogError):
    """A flight log cannot be read or lacks what is needed; the message says why."""


class IdentificationError(SttlogError):
    """The coefficients cannot be identified from the data; the message says why."""
