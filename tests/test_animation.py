"""The sentry animation (an animated GIF of the first slew and the worst moment, or a chosen window, in real time)
and the effort figures."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from parawrist.report.animation import animate_run, animation_frames
from parawrist.sentry.scenario import Scenario, run_scenario, sentry_design
from parawrist.sentry.track import Track


@pytest.fixture(scope="module")
def short_run():
    # a walk of about 9 s with one sharp turn at 4 s
    track = Track.from_waypoints([[12.0, 6.0], [12.0, 0.4], [6.0, -3.0]], speed=1.4, name="L")
    return run_scenario("pid", Scenario(track=track))


def test_frames_cover_the_slew_and_the_worst_moment(short_run):
    idx, labels = animation_frames(short_run, fps=10.0, slew_s=2.0, turn_s=2.0)
    t = short_run.t - short_run.t[0]
    first = idx[[lab == "first slew" for lab in labels]]
    later = idx[[lab != "first slew" for lab in labels]]
    assert t[first[0]] == 0.0 and t[first[-1]] == pytest.approx(2.0, abs=1e-9)
    assert np.allclose(np.diff(t[first]), 0.1)  # one frame every 1 / fps s of run time
    # the second window is centred on the largest pointing error after the slew (and its half window)
    after = int(first[-1]) + 1 + int(round(1.0 / float(short_run.t[1] - short_run.t[0])))
    worst = after + int(np.argmax(short_run.pointing_error[after:]))
    assert later.size and t[later[0]] <= t[worst] <= t[later[-1]]
    assert later[0] > first[-1]  # after the slew, no frame twice
    assert labels[-1].startswith("worst moment")
    assert np.allclose(np.diff(t[later]), 0.1)
    with pytest.raises(ValueError, match="fps"):
        animation_frames(short_run, fps=0.0)


def test_frames_of_a_chosen_window(short_run):
    t0 = float(short_run.t[0])
    idx, labels = animation_frames(short_run, fps=10.0, window=(t0 + 3.0, t0 + 5.0))
    t = short_run.t[idx] - t0
    assert t[0] == pytest.approx(3.0, abs=1e-9) and t[-1] == pytest.approx(5.0, abs=1e-9)  # both ends included
    assert np.allclose(np.diff(t), 0.1) and set(labels) == {f"window {t0 + 3.0:g} to {t0 + 5.0:g} s"}
    end = float(short_run.t[-1])
    for w, what in (((t0 + 5.0, t0 + 3.0), "before"), ((t0 - 1.0, t0 + 2.0), "not inside"),
                    ((t0 + 1.0, end + 1.0), "not inside"), ((t0, float("nan")), "finite")):
        with pytest.raises(ValueError, match=what):
            animation_frames(short_run, fps=10.0, window=w)
    with pytest.raises(ValueError, match="more than"):
        animation_frames(short_run, fps=1000.0, window=(t0, end))  # MAX_FRAMES


def test_z_label_upright(short_run, tmp_path):
    # the 3-D panel's z label is drawn upright (rotation 90, not turned with the axis: it read "(m) Z")
    from matplotlib.figure import Figure

    seen = {}
    orig = Figure.add_subplot

    def spy(self, *a, **k):
        ax = orig(self, *a, **k)
        seen.setdefault("ax", ax)
        return ax

    Figure.add_subplot = spy
    try:
        animate_run(sentry_design(), short_run, tmp_path / "z.gif", fps=5.0, slew_s=0.4, turn_s=0.0, dpi=30)
    finally:
        Figure.add_subplot = orig
    label = seen["ax"].zaxis.label
    assert label.get_text() == "Z (m)" and label.get_rotation() == 90.0
    assert not seen["ax"].zaxis.get_rotate_label(label.get_text())


def test_gif_plays_in_real_time(short_run, tmp_path):
    path = tmp_path / "run.gif"
    seen = []
    out = animate_run(sentry_design(), short_run, path, fps=10.0, slew_s=1.0, turn_s=1.0, dpi=40,
                      progress=lambda d, n: seen.append((d, n)))
    assert out == str(path)
    im = Image.open(path)
    idx, _ = animation_frames(short_run, fps=10.0, slew_s=1.0, turn_s=1.0)
    assert im.n_frames == idx.size == seen[-1][1]
    assert im.info["duration"] == 100  # ms per frame = 1 / fps: real time
    frames = []
    for k in (0, im.n_frames - 1):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB"), dtype=float))
    assert np.abs(frames[0] - frames[1]).mean() > 0.5  # the picture moves
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]  # no temporary file left


def test_effort_figures(short_run, tmp_path):
    from parawrist.report.effort import EFFORT_FIGURES, effort_figures

    paths = effort_figures(sentry_design(), {"pid": short_run, "pid again": short_run}, tmp_path)
    assert [p.rsplit("/", 1)[-1] for p in paths] == list(EFFORT_FIGURES)
    for p in paths:
        im = Image.open(p)
        assert im.size[0] > 800 and im.size[1] > 300  # two rows of panels, readable
    assert effort_figures(sentry_design(), {}, tmp_path / "none") == []


def test_envelope_keeps_every_spike():
    from parawrist.report.effort import envelope

    t = np.arange(100_000) * 1e-3
    y = np.column_stack([np.sin(t), np.cos(t)])
    y[54_321, 0] = 7.0  # one spike
    y[7_777, 1] = -9.0
    te, ye = envelope(t, y, bins=500)
    assert te.shape == (1000,) and ye.shape == (1000, 2)
    assert ye[:, 0].max() == 7.0 and ye[:, 1].min() == -9.0  # the spikes survive
    assert np.all(np.diff(te) >= 0) and te[0] == t[0] and te[-1] == t[-1]
    assert np.allclose(ye.max(axis=0), y.max(axis=0)) and np.allclose(ye.min(axis=0), y.min(axis=0))
    short_t, short_y = envelope(t[:100], y[:100, 0], bins=500)
    assert short_t is not None and short_y.shape == (100,)  # short series untouched
