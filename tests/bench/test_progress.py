"""Progress on stderr (fluidbench.bench.progress): a line now and then when stderr is not a terminal."""

import io

from tqdm import tqdm

from fluidbench.bench.progress import LineProgress, _duration, progress_bar


def test_a_pipe_gets_lines_with_elapsed_and_remaining_time():
    out = io.StringIO()
    p = LineProgress(total=10, initial=2, unit="run", file=out, every_s=0.0)
    p.set_postfix_str("paper_walls / paper / fluid")
    p.update()
    line = out.getvalue().splitlines()[-1]
    assert line.startswith("fluidbench: 3/10 runs, ") and "elapsed, ~" in line and "left" in line
    assert line.endswith("(paper_walls / paper / fluid)")
    p.update(7)
    p.close()
    last = out.getvalue().splitlines()[-1]
    assert last.startswith("fluidbench: 10/10 runs") and "left" not in last and "(" not in last


def test_lines_are_rate_limited_and_nothing_is_printed_without_work():
    out = io.StringIO()
    p = LineProgress(total=100, file=out, every_s=3600.0)
    for _ in range(50):
        p.update()
    assert out.getvalue() == ""  # within the interval: silent
    p.close()
    assert out.getvalue().count("\n") == 1 and "50/100" in out.getvalue()
    idle = io.StringIO()
    LineProgress(total=5, initial=5, file=idle).close()
    assert idle.getvalue() == ""


def test_remaining_time_is_from_this_session_and_durations_read_well():
    p = LineProgress(total=20, initial=10, file=io.StringIO(), every_s=1e9)
    p.update(5)
    began = p._began
    line = p.line(began + 50.0)  # 5 runs in 50 s, 5 to go
    assert "15/20 runs, 50s elapsed, ~50s left" in line
    assert (_duration(42), _duration(425), _duration(3725)) == ("42s", "7m05s", "1h02m")


def test_a_terminal_gets_a_tqdm_bar():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    bar = progress_bar(3, file=Tty())
    assert isinstance(bar, tqdm)
    bar.close()
    assert isinstance(progress_bar(3, file=io.StringIO()), LineProgress)
