"""The terminal progress bar of ``freeplay limits`` (tqdm on stderr, only on a terminal)."""
import io

from freeplay_app.cli import ProgressBar


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_bar_draws_on_a_terminal_with_its_phase():
    s = _Terminal()
    bar = ProgressBar(stream=s)
    bar.phase = "surfaces alone"
    for i in range(5):
        bar(i + 1, 5)
    bar.phase = "combined"
    bar(7, 9)                       # the total may change between phases
    bar.close()
    out = s.getvalue()
    assert "combined" in out and "7/9" in out          # (tqdm redraws at most every 0.1 s: the last state)


def test_bar_is_silent_when_stderr_is_not_a_terminal():
    s = io.StringIO()
    bar = ProgressBar(stream=s)
    bar(1, 2)
    bar.close()
    assert s.getvalue() == ""
