"""Acceptance of search and track in orbit (Wang (2011) chapter 6 applied to SSA) on
``leo-meo-mix`` (1 sidereal day, 60 s steps), as rates over 20 random seeds.

The seeds are ``run_seeds(MASTER_SEED, 20)`` (the master seed of
docs/studies/tracking/, fixed before anything was measured), never one chosen seed; every
configuration runs on the same seeds, so comparisons are paired. The measures are those of
the study (``measure_run`` in docs/studies/tracking/study.py, definitions in its README):

(a) off-GEO false detections left behind at the end (stale "holds an object" decisions made
    while an off-GEO object was in the cell, or written there by a track's move): tracking
    cuts their mean over seeds by at least 5x against identity (the ratio of the means); the
    ordinary false alarms that fall in cells some object crossed (``false_crossed``, the
    study's first count) are reported beside it, not tested (README: their floor is the
    sequential rule's false-alarm rate);
(b) custody: per run, the mean over the off-GEO objects that had a first track of
    custody_steps / steps_since_first_track; the mean of that over seeds is >= 0.8; and, as
    the issue words it, for each object: every tracked off-GEO object at >= 0.8;
(c) GEO-cell errors at the end (sensor, cell pairs at the GEO objects' cells decided
    wrongly): tracking's mean is not above identity's by more than 0.5 per run, and a
    one-sided paired t test of "tracking > identity" is not significant at 5 %;
(d) budget 2 looks per step, tracking on: risk-based allocation ends with fewer errors
    (missed + false + misclassified, summed over sensors) than round-robin, one-sided sign
    test over the paired seeds at 5 %.

A run whose track table grows past the study's cap (``TRACK_CAP``) is stopped and counted
as diverged; one test asserts that none does, and (a)-(d) are evaluated over the seeds on
which the configurations they compare all finished (paired).

A criterion that the tracker does not meet is marked ``xfail(strict=True)`` with the
measured figure: the test states the target, not what the code happens to do. (d) was a
strict xfail until 8f65cf8 (11 runs fewer, 9 more on 345cc13); it passes since confirmed
tracks bound their cells' P(empty) (15 / 5, p = 0.021; docs/studies/tracking/README.md).
(a)-(c) are asked of tracking on the seed's identity map and of tracking on a map that
predicts with the Keplerian-advection transition (``TRACKED``; the second was added after
the study had measured it, on the same seeds, with the same criteria unchanged).

All runs are shared through one module-scoped fixture (100 runs, about 13 minutes on one core beside a busy other).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from ssa.core.seeds import run_seeds

# one worker runs the whole module (its 80 runs are one module fixture: with the runs split
# over two workers each would compute them); .ci/run distributes with --dist loadgroup
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("tracking_acceptance")]

MASTER_SEED = 12
RUNS = 20
SCENARIO = "leo-meo-mix"
CONFIGS = ("identity/unlimited", "tracking/unlimited", "tracking/2", "tracking/2/round-robin",
           "tracking-keplerian/unlimited")
#: the tracking configurations (a)-(c) hold for: tracks on the seed's identity map, and on a
#: map that predicts with the Keplerian-advection transition (``belief.transition``)
TRACKED = ("tracking/unlimited", "tracking-keplerian/unlimited")
#: (b) for each object fails on the identity map (strict xfail below, with the figure)
EACH_XFAIL = pytest.mark.xfail(strict=True, reason=(
    "measured (docs/studies/tracking, code 8f65cf8, confirmed tracks bound their cells' P(empty); these 20 seeds): "
    "85.0 % [80.9, 89.0] of the tracked off-GEO objects of a run keep custody >= 80 % of the time after their "
    "first track (LEO 80.0 %, MEO 95.1 %, HEO/GTO 83.3 %), and no run has all of them there; the mean over "
    "objects is 0.918 (test_b), but the issue asks it of each object: on the identity map a lost LEO track's "
    "object sits in cells decided empty, which no search look revisits: in 53 % of the steps out of custody the "
    "object is in view of sensors that all decided its cell empty, in 37 % out of every sensor's view "
    "(the tracker before the bound, e8e7226: docs/studies/tracking/custody_gaps.md, README \"Where custody is lost\")"))
_STUDY = Path(__file__).resolve().parents[2] / "docs" / "studies" / "tracking" / "study.py"


def _study():
    spec = importlib.util.spec_from_file_location("tracking_study", _STUDY)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def study():
    return _study()


@pytest.fixture(scope="module")
def runs(study):
    """config -> measure -> (RUNS,) array over the seeds, in seed order."""
    seeds = run_seeds(MASTER_SEED, RUNS)
    items = [(SCENARIO, c, s) for c in CONFIGS for s in seeds]
    values = study.measure_many(items, workers=1)
    out = {}
    for i, c in enumerate(CONFIGS):
        chunk = values[i * RUNS:(i + 1) * RUNS]
        out[c] = {k: np.array([v[k] for v in chunk], dtype=float) for k in study.MEASURES}
    return out


def test_every_tracking_run_finishes_with_a_bounded_track_table(runs):
    """No run's track table passes the study's cap (TRACK_CAP tracks; a healthy run holds under 200)."""
    for c in CONFIGS[1:]:
        d = runs[c]["diverged"]
        assert d.sum() == 0, f"{c}: {int(d.sum())}/{RUNS} runs diverged (track table > cap), max tracks " \
                             f"{int(runs[c]['max_tracks'].max())}"


@pytest.mark.parametrize("config", TRACKED)
def test_a_tracking_cuts_off_geo_false_detections_left_behind_fivefold(study, runs, config):
    ident, track = study.finite_pairs(runs["identity/unlimited"]["left_behind"], runs[config]["left_behind"])
    assert len(track) >= RUNS // 2
    ident, track = ident.mean(), track.mean()
    assert ident > 0  # the identity model does leave them behind: the criterion is not empty
    crossed = [np.nanmean(runs[c]["false_crossed"]) for c in ("identity/unlimited", config)]
    ratio, lo, hi = study.ratio_of_means(*study.finite_pairs(runs["identity/unlimited"]["left_behind"],
                                                             runs[config]["left_behind"]))
    # the paired bootstrap's 95 % interval of the ratio lies above 5, not just its estimate
    assert lo >= 5.0, (f"identity {ident:.2f}, tracking {track:.2f}: ratio {ratio:.2f} [{lo:.2f}, {hi:.2f}] "
                       f"(false detections in crossed cells {crossed[0]:.2f} / {crossed[1]:.2f})")


@pytest.mark.parametrize("config", TRACKED)
def test_b_tracking_keeps_custody_of_off_geo_objects_80_percent_of_the_time(runs, config):
    r = runs[config]
    done = r["diverged"] == 0
    assert done.sum() >= RUNS // 2 and np.all(r["offgeo_tracked"][done] > 0)
    custody = r["custody_mean"][done].mean()
    assert custody >= 0.8, f"custody {custody:.3f}"


@pytest.mark.parametrize("config", [pytest.param(TRACKED[0], marks=EACH_XFAIL), TRACKED[1]])
def test_b_each_off_geo_object_is_in_custody_80_percent_of_the_time(runs, config):
    r = runs[config]
    done = r["diverged"] == 0
    share = r["custody_ge80"][done].mean()  # per run: the fraction of tracked off-GEO objects at >= 0.8
    assert share == 1.0, f"{100 * share:.0f} % of the tracked off-GEO objects at >= 80 % custody"


@pytest.mark.parametrize("config", TRACKED)
def test_c_tracking_does_not_raise_geo_errors(study, runs, config):
    ident, track = study.finite_pairs(runs["identity/unlimited"]["geo_errors"], runs[config]["geo_errors"])
    assert len(track) >= RUNS // 2
    diff = track.mean() - ident.mean()
    assert diff <= 0.5, f"tracking {track.mean():.2f}, identity {ident.mean():.2f}"
    # one-sided paired t test of "tracking > identity" (paired_t tests "a < b": swap the roles)
    _, _, _, p_more = study.paired_t(ident, track)
    assert p_more >= 0.05 or diff <= 0, f"tracking above identity: p = {p_more:.3g}"


def test_d_risk_allocation_beats_round_robin_at_two_looks_per_step(study, runs):
    risk, robin = study.finite_pairs(runs["tracking/2"]["errors"], runs["tracking/2/round-robin"]["errors"])
    assert len(risk) >= RUNS // 2
    less, more, ties, p = study.sign_test(risk, robin)
    assert p < 0.05, (f"risk fewer in {less}, more in {more}, tied in {ties} of {RUNS} runs (p = {p:.3g}); "
                      f"means {risk.mean():.1f} / {robin.mean():.1f}")
