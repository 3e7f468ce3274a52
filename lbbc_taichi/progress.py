"""Progress lines on stderr for work that takes more than about a second."""

import math
import sys
import time


class Progress:
    """``progress.update(done, note)`` redraws one stderr line, at most every ``every`` s.

    Nothing is drawn before ``delay`` seconds have passed, so short work stays
    silent; ``quiet`` silences it entirely.  Use as a context manager, or call
    :meth:`close` to end the line.
    """

    def __init__(self, label, total=None, quiet=False, delay=1.0, every=0.5, stream=None):
        self.label, self.total, self.quiet = label, total, quiet
        self.delay, self.every = delay, every
        self.stream = stream or sys.stderr
        if not self.stream.isatty():
            self.every = max(every, 5.0)          # a log, not a live line
        self.start = self._last = time.perf_counter()
        self.shown = False

    def update(self, done, note=""):
        if self.quiet:
            return
        now = time.perf_counter()
        if now - self.start < self.delay or now - self._last < self.every:
            return
        self._last = now
        if self.total:
            width = 24
            fill = int(width * min(done / self.total, 1.0))
            count = f"[{'#' * fill}{'.' * (width - fill)}] {done}/{self.total}"
        else:
            count = str(done)
        line = f"{self.label}: {count} {note}".rstrip()
        self.stream.write(f"\r{line[:150]:<150}" if self.stream.isatty() else line + "\n")
        self.stream.flush()
        self.shown = True

    def close(self):
        if self.shown and self.stream.isatty():
            self.stream.write("\n")
            self.stream.flush()
        self.shown = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def solver_callback(self, tol=None, guard=None):
        """A ``progress(iterations, max_change)`` callback for :func:`solve`.  With ``tol``
        the line gives the seconds left as well, once the change has fallen
        (:class:`Remaining`), and ``guard(remaining)`` sees each estimate: it may raise, to
        stop a solve that would run too long."""
        left = Remaining(tol)

        def callback(it, change):
            seconds = left.add(it, change)
            note = f"iterations, max change {change:.3g}"
            if seconds is not None:
                note += f", about {seconds:,.0f} s left" if math.isfinite(seconds) else \
                    ", no end in sight (the change does not fall)"
                if guard is not None:
                    guard(left)
            self.update(it, note)
        return callback


class Remaining:
    """The seconds an iteration has left to reach ``tol``, from the rate its change falls
    at: between two reports ``(iterations, change)`` a factor ``rate`` an iteration, so
    ``log(tol / change) / log(rate)`` iterations more, at the seconds an iteration took."""

    #: Seconds of reports before an estimate is given (the first sweeps fall unevenly).
    SETTLE = 2.0

    def __init__(self, tol):
        self.tol, self.start, self.first = tol, time.perf_counter(), None
        self.seconds = self.iterations = self.change = None

    def add(self, it, change):
        """The estimate after the report ``(it, change)``: None before there is one, inf
        when the change does not fall."""
        now = time.perf_counter()
        self.iterations, self.change = it, change
        if self.tol is None or not math.isfinite(change) or change <= 0:
            return None
        if self.first is None or now - self.start < self.SETTLE:
            self.first = (it, change, now)
            return None
        it0, c0, t0 = self.first
        if it <= it0:
            return None
        per = (now - t0) / (it - it0)
        rate = (change / c0) ** (1.0 / (it - it0)) if c0 > 0 else 1.0
        if change <= self.tol:
            self.seconds = 0.0
        elif not rate < 1.0:
            self.seconds = float("inf")
        else:
            self.seconds = math.log(self.tol / change) / math.log(rate) * per
        return self.seconds
