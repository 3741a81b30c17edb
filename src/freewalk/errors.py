"""The package's one exception hierarchy.

Every error a user can cause (a bad file, a bad argument, a device that does not
answer) raises a subclass of :class:`FreewalkError` whose message names the file,
line or packet and what is wrong.  The CLI prints that message on one line and
exits with status 2.
"""

from __future__ import annotations

from pathlib import Path


class FreewalkError(Exception):
    """Base class of every error freewalk raises on purpose."""


class ConfigError(FreewalkError):
    """An invalid parameter, option or configuration file."""


class InputError(FreewalkError):
    """Bad input data: a file, a line in it, or a value."""

    def __init__(
        self, message: str, *, path: str | Path | None = None, line: int | None = None
    ) -> None:
        self.path = None if path is None else Path(path)
        self.line = line
        where = ""
        if path is not None:
            where = f"{path}"
            if line is not None:
                where += f":{line}"
            where += ": "
        super().__init__(where + message)


class FormatError(InputError):
    """A file whose format is unknown or malformed (wrong columns, counts, numbers)."""


class MapError(InputError):
    """A map file that is missing, corrupt or inconsistent."""


class RoomError(InputError):
    """A floor plan that is empty, self-intersecting or otherwise unusable."""


class MatchError(FreewalkError):
    """A scan match that could not be made (too few points, no convergence)."""


class DeviceError(FreewalkError):
    """A live device that is missing, not the one asked for, or stopped answering."""


class ProtocolError(DeviceError):
    """A packet that breaks the device protocol (checksum, length, framing)."""


class DependencyError(FreewalkError):
    """An optional dependency that is not installed; the message says what to install."""


def require(module: str, extra: str) -> object:
    """Import an optional dependency or raise a DependencyError naming the extra."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise DependencyError(
            f"this needs the Python package '{module}', which is not installed: "
            f"pip install 'freewalk[{extra}]'"
        ) from exc
