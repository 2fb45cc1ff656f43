"""The one progress bar (drake_pinch.progress) in its counting form, as reproduce and sweep use
it: done/total, failures, ETA; plain lines without carriage returns off a terminal, tqdm on one.
(The simulated-seconds form: tests/test_trust.py.)"""

import io
import re

from drake_pinch.progress import Progress


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def _sweep(stream, total=20, initial=5):
    bar = Progress(total, "  ", "runs", stream=stream, initial=initial)
    for k in range(initial, total):
        bar.update(k % 4 == 0, f"run {k}: {'diverged' if k % 4 == 0 else 'ok'}")
    bar.close()
    return bar


def test_counting_off_a_terminal_writes_a_line_per_step_with_failures_and_eta():
    stream = io.StringIO()
    bar = _sweep(stream)
    assert bar.failed == 3  # runs 8, 12 and 16
    text = stream.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    # a resumed sweep starts at 5/20 = 25 %: a line at each further 10 % and the last
    assert [int(ln.split("%")[0]) for ln in lines] == [30, 40, 50, 60, 70, 80, 90, 100]
    last = lines[-1]
    assert "20/20 runs" in last and "3 failed; run 19: ok" in last
    # elapsed<ETA, as tqdm writes them
    assert all(re.search(r"\[\d\d:\d\d<\d\d:\d\d\]", ln) for ln in lines)


def test_counting_on_a_terminal_is_a_tqdm_bar():
    stream = _Terminal()
    _sweep(stream)
    text = stream.getvalue()
    assert "\r" in text  # redrawn in place
    assert "20/20 runs" in text and "3 failed" in text
