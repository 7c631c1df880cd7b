"""The progress bar (tisph/app/progress.py): simulated time from 0 to t_end, never backwards, never past the end."""
import io

from tisph.app.progress import advance, time_bar


def test_bar_follows_simulated_time_and_stays_in_range(monkeypatch):
    out = io.StringIO()
    monkeypatch.setattr("sys.stderr", out)
    bar = time_bar(2.0, "shear_drop")
    advance(bar, 0.75, "step 10")
    assert bar.n == 0.75 and bar.postfix == "step 10"
    advance(bar, 0.5, "step 11")  # a time before the last one (a resumed row) does not move it back
    assert bar.n == 0.75
    advance(bar, 2.0 + 1e-9, "step 30")  # the last step overshoots t_end by round-off
    assert bar.n == bar.total == 2.0
    bar.close()
    assert "shear_drop" in out.getvalue() and "t = 2 of 2" in out.getvalue()
