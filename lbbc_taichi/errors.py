"""The one error type the library raises for a user's mistake."""


class LbbcError(ValueError):
    """Bad input: a scene, map, option or backend that cannot be used.

    The message is one line naming the file (where there is one), the key or
    line, and what was expected.  The CLI prints it and exits with code 2.
    """

