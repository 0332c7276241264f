"""A run on a user's track speaks of that track (issue 19): the report, the findings and the CLI's human
output say "your track 'NAME'", never Tab. 2's walking / running intruder nor its points, and do not list
the variants a track run cannot have as "not run"; ``--animate-window``; the figure glitches."""

from __future__ import annotations

import contextlib
import html
import io
import json
import re

import numpy as np
import pytest

from parawrist.assessment import FreeRoll
from parawrist.cli import main
from parawrist.report import html as rhtml
from parawrist.report.text import finding_text

#: An L-shaped walk 12 m in front of the mount, one sharp turn at 5 s (about 10 s in all).
TRACK_CSV = "t,x,y\n0.0,12,6\n5.0,12,-1\n10.0,6,-4\n"


def _cli(argv):
    """``parawrist ARGV``: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _text(path):
    s = open(path, encoding="utf-8").read()
    s = re.sub(r"<style>.*?</style>", " ", s, flags=re.S)
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", s)).split())


@pytest.fixture(scope="module")
def track_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("words")
    track = d / "ell.csv"
    track.write_text(TRACK_CSV)
    out = d / "out"
    code, stdout, err = _cli(["sentry", "--out", str(out), "--track", str(track), "--variants", "walking",
                              "--controllers", "pid", "--no-figures", "--animate", "--animate-window", "4", "6"])
    assert code == 0, err
    return out, stdout


def test_report_speaks_of_the_track(track_run):
    out, _ = track_run
    text = _text(out / "report.html")
    assert "your track 'ell.csv'" in text
    for tab2 in ("walking intruder", "running intruder", "Tab. 2 point", "points 2, 3, 4", "not run",
                 "running RMS", "first turn"):
        assert tab2 not in text, tab2
    assert "from t = 4 s to 6 s" in text  # the animation's caption says its window


def test_human_output_speaks_of_the_track(track_run):
    _, stdout = track_run
    assert "your track 'ell.csv'" in stdout.splitlines()[0]
    assert "intruder" not in stdout and "not run" not in stdout


def test_animation_window_recorded(track_run):
    out, _ = track_run
    m = json.loads((out / "metrics.json").read_text())
    assert m["animation"]["window_s"] == [4.0, 6.0]
    from PIL import Image

    assert Image.open(out / "animation.gif").n_frames == 41  # 4 to 6 s at 20 frames a second, both ends


@pytest.mark.parametrize("argv, what", [
    (["--animate-window", "6", "4", "--animate"], "before"),
    (["--animate-window", "-1", "4", "--animate"], "not inside"),
    (["--animate-window", "2", "30", "--animate"], "not inside"),
    (["--animate-window", "2", "4"], "only with --animate"),
    (["--animate-window", "2", "nan", "--animate"], "finite"),
])
def test_bad_animate_window_exits_2(tmp_path, argv, what):
    track = tmp_path / "ell.csv"
    track.write_text(TRACK_CSV)
    code, stdout, err = _cli(["sentry", "--out", str(tmp_path / "never"), "--track", str(track),
                              "--controllers", "pid", *argv])
    assert code == 2 and stdout == "" and not (tmp_path / "never").exists()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--animate-window" in lines[0] and what in lines[0], err


def test_animate_window_longer_than_the_limit_exits_2(tmp_path):
    rows = "t,x,y\n0,12,-30\n100,12,30\n"
    track = tmp_path / "long.csv"
    track.write_text(rows)
    code, stdout, err = _cli(["sentry", "--out", str(tmp_path / "never"), "--track", str(track),
                              "--controllers", "pid", "--animate", "--animate-window", "0", "90"])
    assert code == 2 and stdout == ""
    assert len(err.strip().splitlines()) == 1 and "longer than 60 s" in err


def test_free_roll_finding_names_tab2_points_only_on_tab2():
    f = FreeRoll(paper_roll=0.01, after_s=2.0, median_inverse_condition_schedule=0.2,
                 median_inverse_condition_paper=0.1, best_schedule="pid", best_paper="pid",
                 rms_schedule_mrad=0.1, rms_paper_mrad=0.2)
    assert "Tab. 2 points 3 and 5" in finding_text(f)
    mine = finding_text(f, "circle.csv")
    assert "Tab. 2" not in mine and "your track 'circle.csv'" in mine


def test_ground_map_numbers_thinned_on_a_long_track(monkeypatch):
    from parawrist.report import figures
    from parawrist.sentry.scenario import Scenario
    from parawrist.sentry.track import Track

    got = {}
    monkeypatch.setattr(figures, "save_figure", lambda fig, path: got.setdefault("fig", fig) and [str(path)])
    n = 81
    ys = np.where(np.arange(n) % 2 == 0, -8.0, 8.0)
    track = Track(t=2.0 * np.arange(n), xy=np.column_stack([5.0 + 0.4 * np.arange(n), ys]), name="zig")
    figures.ground_map_figure({}, "unused.png", scenario=Scenario(track=track))
    ax = got["fig"].axes[0]
    numbers = [t for t in ax.texts if t.get_text().isdigit()]
    assert 8 <= len(numbers) <= figures._MAP_LABELS  # not 81 overlapping labels
    assert any("one row in" in t.get_text() for t in ax.texts)
    # Tab. 2: its 12 points, all numbered
    got.clear()
    figures.ground_map_figure({}, "unused.png", scenario=Scenario())
    assert sorted(int(t.get_text()) for t in got["fig"].axes[0].texts if t.get_text().isdigit()) == list(range(1, 13))


def test_a_cell_of_metrics_breaks_only_between_them():
    cell = rhtml._Html(", ".join(f"<span class='nw'>{x}</span>" for x in ("0.01 deg", "chatter 0 %",
                                                                          "out of reach 0.0 s")))
    t = rhtml._table(["run"], [[cell], ["a < b"]])
    assert "<span class='nw'>out of reach 0.0 s</span>" in t and "a &lt; b" in t  # plain cells still escaped
    assert ".nw { white-space: nowrap; }" in rhtml._CSS
