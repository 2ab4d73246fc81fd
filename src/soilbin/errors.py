"""The exception types users see.

Every bad input raises :class:`InputError` with a one-line message naming the field, the value
given and what is allowed; the CLI prints that line and exits with status 2.
"""


class SoilbinError(Exception):
    """Base class of soilbin's own errors."""


class InputError(SoilbinError, ValueError):
    """Bad user input: a one-line message naming the field, the value and what is allowed.

    Examples
    --------
    >>> raise InputError("restitution", 1.5, "in (0, 1]")
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: restitution = 1.5 is not allowed: must be in (0, 1]
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is not allowed: must be {allowed}")


class CapacityError(SoilbinError, RuntimeError):
    """A fixed-capacity engine buffer overflowed; the message names the capacity to raise."""
