"""Progress as plain lines, for ``verbose`` fits and ``run(progress=True)``
without tqdm."""

from __future__ import annotations

import sys
import time


class Lines:
    """Prints `prefix 1,200/5,000 unit (24%), 310.0 unit/s, about 12 s left`
    on ``sys.<stream>`` at most every `every` seconds, and always the last
    line (the count reached its length, or `finished`), which says how long
    it took, once."""

    def __init__(self, prefix: str, unit: str, stream: str = "stderr", every: float = 1.0) -> None:
        self.prefix = prefix
        self.unit = unit
        self.stream = stream
        self.every = every
        self.started = time.monotonic()
        self.printed: float | None = None
        self.done = False

    def __call__(self, position: int, length: int, finished: bool = False) -> None:
        now = time.monotonic()
        last = finished or (length > 0 and position >= length)
        if self.done:
            return
        if not last and self.printed is not None and now - self.printed < self.every:
            return
        self.printed = now
        self.done = last
        elapsed = now - self.started
        unit = self.unit
        line = f"{self.prefix} {position:,}/{length:,} {unit}"
        if length:
            line += f" ({100 * position / length:.0f}%)"
        if elapsed > 0 and position > 0:
            rate = position / elapsed
            line += f", {rate:,.1f} {unit}/s"
            if length > position:
                line += f", about {(length - position) / rate:.0f} s left"
        if last:
            line += f", done in {elapsed:.1f} s"
        print(line, file=getattr(sys, self.stream), flush=True)
