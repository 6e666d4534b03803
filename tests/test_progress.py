"""Progress bars: tqdm on a terminal, nothing at all elsewhere or with quiet=True."""

import io
import subprocess
import sys
import time

from handover_drake.progress import Progress, progress


class Terminal(io.StringIO):
    """A stream that says it is a terminal, to see what a user would see."""

    def isatty(self):
        return True


def test_a_terminal_gets_a_tqdm_bar():
    out = Terminal()
    assert list(progress(range(8), label="trials", stream=out)) == list(range(8))
    text = out.getvalue()
    final = text.split("\r")[-1]
    assert final.startswith("trials: 100%") and "8/8" in final
    assert "|" in final  # tqdm's bar


def test_update_is_absolute_and_a_quantity_prints_rounded():
    out = Terminal()
    bar = Progress(2.0, "handover", stream=out, unit="s", interval=0)
    for t in (0.1, 0.2, 0.30000000000000004, 1.5, 2.0):
        bar.update(t)
    assert bar._bar.n == 2.0  # the increments add up to the last absolute value
    bar.close()
    final = out.getvalue().split("\r")[-1]
    assert "2.00/2.00s" in final and "100%" in final
    assert "0.30000000000000004" not in out.getvalue()


def test_advance_counts():
    out = Terminal()
    with Progress(10, "tasks", stream=out) as bar:
        bar.advance(4)
        bar.advance(6)
    assert "10/10" in out.getvalue().split("\r")[-1]


def test_silent_when_not_a_terminal_or_quiet():
    for stream, quiet in ((io.StringIO(), False), (Terminal(), True)):
        assert list(progress(range(5), label="x", stream=stream, quiet=quiet)) == list(range(5))
        bar = Progress(2.0, "sim", stream=stream, quiet=quiet, unit="s")
        bar.update(1.0)
        bar.close()
        assert stream.getvalue() == ""
        assert not bar.enabled


def test_default_stream_is_stderr_and_a_pipe_is_quiet():
    # stderr is a pipe here: the bar must not write a byte, whatever it is asked.
    code = ("from handover_drake.progress import Progress\n"
            "b = Progress(3, 'x')\n"
            "b.advance(); b.advance(); b.advance(); b.close()\n"
            "print(b.stream is __import__('sys').stderr, b.enabled)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["True", "False"]
    assert result.stderr == ""


def test_a_count_advanced_by_default_steps_prints_as_a_count():
    # bench advances one step per benchmark with advance(): a count, shown as 3/3, never 3.0/3.
    out = Terminal()
    with Progress(3, "bench", stream=out) as bar:
        for _ in range(3):
            bar.advance()
    final = out.getvalue().split("\r")[-1]
    assert "| 3/3 " in final and "3.0" not in final, final


def test_redraws_are_rate_limited_and_close_draws_the_end_once():
    out = Terminal()
    bar = Progress(20_000, "trials", stream=out, interval=0.1)
    start = time.perf_counter()
    for _ in range(20_000):
        bar.advance(1)
    elapsed = time.perf_counter() - start
    drawn = out.getvalue()
    # At most one redraw per 0.1 s (plus the first draw and one at a boundary), not one per step.
    assert drawn.count("\r") <= 2 + elapsed / 0.1, (drawn.count("\r"), elapsed)
    assert "20000/20000" not in drawn  # the last steps came within the interval: not drawn yet
    bar.close()
    end = out.getvalue()[len(drawn):]
    assert end.startswith("\r") and end.endswith("\n"), repr(end)  # the final state, on its own line
    assert "trials: 100%" in end and "20000/20000" in end
    bar.close()
    assert out.getvalue() == drawn + end  # a second close draws nothing
