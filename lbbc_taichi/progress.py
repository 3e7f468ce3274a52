"""Progress lines on stderr for work that takes more than about a second."""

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

    def solver_callback(self):
        """A ``progress(iterations, max_change)`` callback for :func:`solve`."""
        return lambda it, change: self.update(it, f"iterations, max change {change:.3g}")
