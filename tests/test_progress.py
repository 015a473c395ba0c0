"""Progress reports: a line every few seconds when piped, counts from several threads."""

from __future__ import annotations

import io
import threading

from fuzzyrled.progress import Progress


def test_lines_mode_writes_nothing_for_work_shorter_than_the_interval() -> None:
    out = io.StringIO()
    with Progress(100, "quick", unit="samples", mode="lines", stream=out, interval=3600) as bar:
        for _ in range(100):
            bar.advance()
    assert out.getvalue() == ""


def test_lines_mode_reports_counts_and_a_last_line() -> None:
    out = io.StringIO()
    with Progress(20.0, "simulating x", unit="s", mode="lines", stream=out, interval=0) as bar:
        bar.update_to(5)
        bar.update_to(4)  # going back is ignored
        bar.update_to(25)  # past the end counts as the end
    lines = out.getvalue().splitlines()
    assert lines[:2] == ["simulating x: 5/20 s (25 %)", "simulating x: 20/20 s (100 %)"]
    assert lines[2].startswith("simulating x: done, 20/20 s in ")


def test_none_mode_writes_nothing_and_counts_from_threads_add_up() -> None:
    out = io.StringIO()
    bar = Progress(4000, "sweep", unit="samples", mode="none", stream=out)
    threads = [threading.Thread(target=lambda: [bar.advance() for _ in range(1000)])
               for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    bar.close()
    assert bar.done == 4000 and out.getvalue() == ""


def test_bar_mode_draws_a_tqdm_bar_on_the_stream() -> None:
    out = io.StringIO()
    with Progress(8, "sweep", unit="samples", mode="bar", stream=out) as bar:
        bar.update_to(8)
    assert "sweep: 100%" in out.getvalue() and "8/8 samples" in out.getvalue()


def test_auto_mode_is_lines_off_a_terminal() -> None:
    assert Progress(1, "x", stream=io.StringIO()).mode == "lines"


def test_finish_completes_work_that_ended_before_its_total() -> None:
    out = io.StringIO()
    with Progress(40.0, "simulating x", unit="s", mode="lines", stream=out, interval=0) as bar:
        bar.update_to(15.4)
        bar.finish()
    assert out.getvalue().splitlines()[-1].startswith("simulating x: done, 15.4/15.4 s in ")
    drawn = io.StringIO()
    with Progress(40.0, "simulating x", unit="s", mode="bar", stream=drawn) as bar:
        bar.update_to(10.0)
        bar.finish()
    assert "100%" in drawn.getvalue() and "10/10 s" in drawn.getvalue()
    untouched = Progress(8, "sweep", mode="none", stream=io.StringIO())
    untouched.finish()  # nothing done: the total stays
    assert untouched.total == 8
