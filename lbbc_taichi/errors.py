"""The one error type the library raises for a user's mistake."""


class LbbcError(ValueError):
    """Bad input: a scene, map, option or backend that cannot be used.

    The message is one line naming the file (where there is one), the key or
    line, and what was expected.  The CLI prints it and exits with code 2.
    """


def where(source, key=None):
    """Format the ``file: key`` prefix of an error message."""
    parts = [str(p) for p in (source, key) if p not in (None, "")]
    return ": ".join(parts)


def fail(source, key, expected):
    """Raise :class:`LbbcError` as ``source: key: expected``."""
    prefix = where(source, key)
    raise LbbcError(f"{prefix}: {expected}" if prefix else str(expected))
