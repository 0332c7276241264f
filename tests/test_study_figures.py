"""The study's figures are drawn for the study's own design (a user's ``--design``), not the default."""

import numpy as np

import parawrist as pw
import parawrist.report.figures as figures
from parawrist.sentry.scenario import Scenario
from parawrist.sentry.study import run_study
from parawrist.sentry.track import Track


def test_the_error_figures_get_the_studys_design(tmp_path, monkeypatch):
    design = pw.Design.preset("paper-initial")
    track = Track(t=np.array([0.0, 2.0]), xy=np.array([[12.0, 2.0], [12.0, 4.0]]), name="short")
    study = run_study({"walking": Scenario(track=track)}, controllers=("pid",), design=design)
    seen = []

    def recorder(run, path, *, legs=False, design=None, title=None, window=5.0):
        seen.append(design)
        return []

    monkeypatch.setattr(figures, "euler_error_figure", recorder)
    figures.study_figures(study, tmp_path)
    # the leg-length errors of Fig. 6 come from IK of this design (the default one drew ~50 mm at t = 0)
    assert seen == [design]
