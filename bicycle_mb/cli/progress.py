"""What the progress displays of the long commands (``simulate``, ``study``) share: the stream (stderr by
default), whether it is a terminal (one redrawn line) or not (a line at a time), and ending the line."""

from __future__ import annotations

import sys

__all__ = ["StreamProgress"]


class StreamProgress:
    """Base of a progress display: ``stream``, ``tty`` and ``shown``; :meth:`close` ends a redrawn line."""

    def __init__(self, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.shown = False

    def close(self) -> None:
        if self.shown and self.tty:
            self.stream.write("\n")
            self.stream.flush()
