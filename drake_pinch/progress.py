"""Progress bars on stderr, through tqdm: the one progress bar of the project (a run's simulated
seconds in sim.py; the cases of reproduce and the runs of a sweep, with their failures, by
drake_pinch.sweep.runner.run_tasks).

On a terminal, tqdm's bar redraws one line in place. Anywhere else (a log file, a pipe, CI),
carriage returns would pile the updates into one long line, so the bar writes a plain line
each time another `step` of the total is done, and the last line when it closes. Both show
done/total, the elapsed time and the ETA (tqdm's remaining time, from the rate since start).
"""

from __future__ import annotations

import math
import sys
import time

from tqdm import tqdm

#: Fraction of the total between two lines when stderr is not a terminal.
STEP = 0.1


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or not a real stream
        return False


class Progress:
    """A progress bar for `total` units (floats allowed: simulated seconds).

    Two ways to advance it: update_to(n) sets the amount done (a run's simulated time);
    update(failed=...) counts one more finished unit (a sweep's run), and then the bar also
    shows how many of them failed.

    Args:
        total: the amount at 100 %.
        desc: text before the bar.
        unit: the unit of `total`, shown after the counts.
        stream: where to write (default sys.stderr, looked up when the bar is made).
        step: the fraction between two lines when `stream` is not a terminal.
        initial: the amount already done before this bar (a resumed sweep's finished runs);
            the ETA counts only what is done from here.
    """

    def __init__(self, total: float, desc: str = "", unit: str = "", stream=None,
                 step: float = STEP, initial: float = 0):
        self.stream = sys.stderr if stream is None else stream
        self.total, self.desc, self.unit, self.step = total, desc, unit, step
        self.initial = initial
        self.n, self.postfix = initial, ""
        self.failed = 0
        self.t0 = time.perf_counter()
        self.closed = False
        self._last_line = -1  # the last `step` multiple a plain line was written for
        self._bar = None
        if _is_terminal(self.stream):
            self._bar = tqdm(total=total, initial=initial, desc=desc, file=self.stream,
                             leave=True, dynamic_ncols=True, bar_format=self._bar_format())

    def _bar_format(self) -> str:
        counts = "{n:.2f}/{total:.2f}" if isinstance(self.total, float) else "{n}/{total}"
        unit = f" {self.unit}" if self.unit else ""
        return ("{desc}{percentage:3.0f}%|{bar}| " + counts + unit
                + " [{elapsed}<{remaining}]{postfix}")

    def update(self, failed: bool = False, note: str = "") -> None:
        """One more unit done (`failed`: it did not end ok); `note` (what just finished) goes
        after the failure count."""
        self.failed += bool(failed)
        text = f"{self.failed} failed" + (f"; {note}" if note else "")
        self.update_to(self.n + 1, text)

    def update_to(self, n: float, postfix: str = "") -> None:
        """Sets the amount done to `n` and the text after the bar to `postfix`."""
        if self.closed:
            return
        self.n, self.postfix = min(n, self.total), postfix
        if self._bar is not None:
            self._bar.n = self.n
            self._bar.set_postfix_str(postfix, refresh=False)
            self._bar.refresh()
            return
        fraction = self.n / self.total if self.total > 0 else 1.0
        index = math.floor(fraction / self.step + 1e-9)  # 1e-9: 0.3 / 0.1 is 2.9999999999999996
        if index > self._last_line and fraction < 1.0:
            self._write_line()
            self._last_line = index

    def _write_line(self) -> None:
        line = tqdm.format_meter(self.n, self.total, time.perf_counter() - self.t0,
                                 ncols=80, prefix=self.desc, ascii=True, initial=self.initial,
                                 bar_format=self._bar_format(), postfix=self.postfix or None)
        self.stream.write(line.rstrip() + "\n")
        self.stream.flush()

    def close(self) -> None:
        """Writes the final state (once)."""
        if self.closed:
            return
        self.closed = True
        if self._bar is not None:
            self._bar.close()
        else:
            self._write_line()
