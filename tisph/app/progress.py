"""The progress bar of a run over simulated time: tqdm on stderr (redrawn in place on a terminal; in a log,
a line every 30 s of wall time)."""
import sys

from tqdm import tqdm


def time_bar(t_end: float, label: str):
    """A tqdm bar from t = 0 to t_end; advance it with ``advance(bar, t, note)``."""
    tty = sys.stderr.isatty()
    return tqdm(total=t_end, desc=label, unit="t", file=sys.stderr, mininterval=0.1 if tty else 30.0,
                bar_format="{desc} {percentage:5.1f}%|{bar:30}| t = {n:.4g} of {total:.4g} "
                           "[{elapsed} elapsed, {remaining} left{postfix}]")


def advance(bar, t: float, note: str = ""):
    """Move the bar to simulated time t (it never moves back), with a note such as the step."""
    bar.set_postfix_str(note, refresh=False)
    bar.update(max(min(t, bar.total) - bar.n, 0.0))
