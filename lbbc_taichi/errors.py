"""The one error type the library raises for a user's mistake."""


class LbbcError(ValueError):
    """Bad input: a scene, map, option or backend that cannot be used.

    The message is one line naming the file (where there is one), the key or
    line, and what was expected.  The CLI prints it and exits with code 2.
    """



class LbbcWarning(UserWarning):
    """Something a user should know that is not an error; the CLI prints it as one line."""


class NotConvergedWarning(LbbcWarning):
    """An iterative solve ran out of ``max_iter`` before its tolerance: its field is what
    the iterations reached (``SolveResult.converged`` is False).  The CLI prints it as one
    line."""


class DirectTooLargeWarning(LbbcWarning):
    """The log field's default method, ``direct``, would need more memory for its
    factorization than it may take: the ordered sweeps solve the field instead (the result's
    ``method`` says which).  The CLI prints it as one line."""


class DirectInexactWarning(LbbcWarning):
    """The log field's default method, ``direct``, gave a field that fails its check: on a
    large cluttered map the factorization (float64) can lose couplings below float64's
    range, which only the CPU factors again in scaled arithmetic.  The ordered sweeps
    finished that field from the direct one (the result's ``method`` and ``note`` say so).
    The CLI prints it as one line."""
