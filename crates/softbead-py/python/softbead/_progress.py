"""What a long call shows while it runs: a tqdm bar when tqdm can be imported,
else one line on standard error that updates in place (a new line per note).

The extension module calls, with the GIL taken back between two steps,
``start(first, total)``, ``update(position, text)``, ``note(text)`` and
``close()``.
"""

import sys
import time


class LineProgress:
    """One line that updates in place on a terminal: position/total, the
    text, elapsed and ETA; elsewhere (a log file, CI) a plain line every
    twentieth of the way, as the ``softbead`` program prints."""

    def __init__(self, unit="step", stream=None):
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.first = 0
        self.total = 0
        self.started = time.monotonic()
        self.shown = 0.0
        self.open_line = False
        self.in_place = getattr(self.stream, "isatty", lambda: False)()
        self.twentieth = 0

    def start(self, first, total):
        self.first, self.total = first, total
        self.started = time.monotonic()

    def update(self, position, text):
        now = time.monotonic()
        if self.in_place:
            # At most ten redraws a second, and always the last one.
            if now - self.shown < 0.1 and position < self.total:
                return
        else:
            twentieth = position * 20 // max(self.total, 1)
            if twentieth <= self.twentieth and position < self.total:
                return
            self.twentieth = twentieth
        self.shown = now
        elapsed = now - self.started
        done = max(position - self.first, 1)
        eta = elapsed / done * max(self.total - position, 0)
        line = (
            f"{self.unit} {position}/{self.total}  {text}  "
            f"elapsed {elapsed:.1f}s  ETA {eta:.1f}s"
        )
        if self.in_place:
            self.stream.write("\r" + line + "\x1b[K")
            self.open_line = True
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def note(self, text):
        if self.open_line:
            self.stream.write("\n")
            self.open_line = False
        self.stream.write(text + "\n")
        self.stream.flush()

    def close(self):
        if self.open_line:
            self.stream.write("\n")
            self.open_line = False
        self.stream.flush()


class TqdmProgress:
    """The same calls on a tqdm bar (``tqdm.auto``: a widget in a notebook)."""

    def __init__(self, tqdm, unit="step"):
        self.tqdm = tqdm
        self.unit = unit
        self.bar = None

    def start(self, first, total):
        self.bar = self.tqdm(total=total, initial=first, unit=self.unit)

    def update(self, position, text):
        if self.bar is not None:
            self.bar.n = position
            self.bar.set_postfix_str(text, refresh=False)
            self.bar.refresh()

    def note(self, text):
        if self.bar is not None:
            self.bar.write(text)
        else:
            print(text, file=sys.stderr)

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def make_progress(show, unit="step"):
    """The progress object for ``show`` (False or None: nothing)."""
    if not show:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return LineProgress(unit)
    return TqdmProgress(tqdm, unit)
