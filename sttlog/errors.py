"""Domain errors. The CLI turns each into a one-line message and exit code 2.

An error may name the settings that fix it (``settings``): dotted names of the reader's
config (``"topics.pose"`` is ``[topics] pose`` in the TOML file and
``ReadConfig(topics={"pose": ...})``; ``"rudder.servo_index"`` is ``[rudder] servo_index``)
or keyword arguments of the function that raised (``"acceptance_radius"``). The message
itself names the setting the same way a library user sets it; the command line adds the
flag that sets it (``sttlog.cli._app.reports_errors``).
"""

from __future__ import annotations

from collections.abc import Iterable


class SttlogError(Exception):
    """Base class of every error sttlog reports to a user.

    Parameters
    ----------
    *args
        The message (as for Exception).
    setting : str or iterable of str, optional
        The setting(s) that fix the problem, in the order the message names them.
    """

    settings: tuple[str, ...]

    def __init__(self, *args: object, setting: str | Iterable[str] | None = None) -> None:
        super().__init__(*args)
        if setting is None:
            self.settings = ()
        elif isinstance(setting, str):
            self.settings = (setting,)
        else:
            self.settings = tuple(setting)

    @property
    def setting(self) -> str | None:
        """The first setting named, or None."""
        return self.settings[0] if self.settings else None

    def __reduce__(self) -> tuple[object, ...]:
        # Keep the settings across pickling (errors travel back from Dask workers).
        return (_rebuild, (type(self), self.args, self.settings))


def _rebuild(cls: type[SttlogError], args: tuple[object, ...],
             settings: tuple[str, ...]) -> SttlogError:
    return cls(*args, setting=settings)


class InputError(SttlogError, ValueError):
    """An argument or input value is invalid; the message says which and what to do."""


class LogError(SttlogError):
    """A flight log cannot be read or lacks what is needed; the message says why."""


class IdentificationError(SttlogError):
    """The coefficients cannot be identified from the data; the message says why."""
