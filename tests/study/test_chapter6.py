"""Chapter-6 studies (ssa.study.chapter6) and their commands: Tables 6.1-6.3 against an
independent brute-force simulation, the orderings of Figures 6.2-6.4, the 10-cell problem."""

import math

import numpy as np
import pytest

from cli.main import main
from ssa.core.detection import detection_risks, run_sequential_detection
from ssa.core.thresholds import (
    one_look_ahead_detection_risks,
    one_look_ahead_thresholds,
)
from ssa.study.chapter6 import (
    SEED_DETECTION,
    run_detection_study,
    run_estimation_study,
    run_integrated_study,
)
from ssa.study.chapter6.estimation import SEED_ESTIMATION
from ssa.study.table import Table

C_D0, C_D1 = 1.0, 0.3


def brute_force_detection(prior, beta, c_obs, runs, rng, block=256):
    """Independent of the library's loop: whole observation paths are drawn up front,
    the posterior after k looks is written from the counts (prior odds times the
    likelihood ratio), and the stop is the first k where the one-look-ahead stop risk
    is no larger than the best look risk (written out here)."""
    lr = math.log(beta / (1 - beta))
    logit0 = math.log(prior / (1 - prior))
    stop_k = np.full(runs, -1)
    p_stop = np.full(runs, np.nan)
    net = np.zeros(runs)  # correct minus wrong looks so far
    pending = np.arange(runs)
    k0 = 0

    def stops(p):
        stop = np.minimum(C_D0 * p, C_D0 * (1 - p))
        look = c_obs + C_D1 * np.minimum(np.minimum(p, 1 - p), min(beta, 1 - beta))
        return stop <= look

    p0 = 1 / (1 + math.exp(-logit0))
    if stops(np.array([p0]))[0]:
        return np.zeros(runs, int), np.full(runs, p0)
    while pending.size:
        steps = np.where(rng.random((pending.size, block)) < beta, 1.0, -1.0)  # Y = X = 1 w.p. beta
        path = net[pending, None] + np.cumsum(steps, axis=1)
        p = 1 / (1 + np.exp(-(logit0 + lr * path)))
        hit = stops(p)
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
        done = first >= 0
        stop_k[pending[done]] = k0 + first[done] + 1
        p_stop[pending[done]] = p[done, first[done]]
        net[pending] = path[:, -1]
        pending = pending[~done]
        k0 += block
    return stop_k, p_stop


def _compare(prior, beta, c_obs, runs, seed):
    lib = run_sequential_detection(prior, beta, c_obs, runs, np.random.default_rng(np.random.SeedSequence(seed)),
                                   c_d=(C_D0, C_D1))
    k, p = brute_force_detection(prior, beta, c_obs, runs, np.random.default_rng(np.random.SeedSequence(seed + 1000)))
    for a, b in ((lib.missed.astype(float), (p < 0.5).astype(float)), (lib.observations.astype(float), k.astype(float))):
        se = math.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
        assert abs(a.mean() - b.mean()) <= 4 * se + 1e-12, (prior, beta, c_obs, a.mean(), b.mean(), se)


@pytest.mark.parametrize("row", SEED_DETECTION[:3] + SEED_DETECTION[5:7], ids=lambda r: f"{r[0]}-{r[1]}-{r[2]}-{r[3]}")
def test_tables_6_1_to_6_3_agree_with_brute_force_quick(row):
    _compare(row[1], row[2], row[3], 2000, 11)


@pytest.mark.slow
@pytest.mark.parametrize("row", SEED_DETECTION, ids=lambda r: f"{r[0]}-{r[1]}-{r[2]}-{r[3]}")
def test_tables_6_1_to_6_3_agree_with_brute_force_10000_runs(row):
    _compare(row[1], row[2], row[3], 10_000, 23)


def test_thresholds_and_table_columns():
    for c_obs, lo in ((0.01, 0.0143), (0.05, 0.0714), (0.1, 0.1429)):
        pl, pu = one_look_ahead_thresholds(0.6, c_obs, C_D0, C_D1)
        assert round(pl, 4) == lo and round(pu, 4) == round(1 - lo, 4)
    st = run_detection_study(300, 3)
    for col in ("prior", "beta", "c_obs", "pi_L", "pi_U", "mean_p_hat", "p_missed", "mean_observations"):
        assert col in st.table.columns
    assert len(st.table) == 9
    t = Table.read_csv(st.to_csv(), text=True)
    assert t["pi_L"][6] == pytest.approx(0.1 / 7)
    assert "Tables 6.1-6.3" in st.to_markdown()
    # the same seed gives the same table
    assert run_detection_study(300, 3).table.equals(st.table)


def test_broadcast_risks_equal_the_scalar_estimators():
    rng = np.random.default_rng(0)
    p = rng.uniform(0, 1, 50)
    for beta in (0.3, 0.6, 0.8):
        np.testing.assert_array_equal(detection_risks(p, beta, 0.05), one_look_ahead_detection_risks(p, beta, 0.05))
    betas = rng.uniform(0.05, 0.95, 50)
    cs = rng.uniform(0, 0.2, 50)
    r = detection_risks(p, betas, cs)
    for i in range(50):
        np.testing.assert_allclose(r[i], one_look_ahead_detection_risks(p[i], betas[i], cs[i]), rtol=0, atol=1e-15)


# -- Figures 6.2-6.4 ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def estimation():
    return run_estimation_study(2000, 5, steps=50)


def _means(study, varied, reading):
    t = study.table
    sel = (t["varied"] == varied) & (t["reading"] == reading)
    order = np.argsort(t["value"][sel])
    return t["value"][sel][order], t["measurements"][sel][order].astype(float)


def test_more_measurements_when_R_larger(estimation):
    _, m = _means(estimation, "R", "once")
    assert np.all(np.diff(m) > 0), m


def test_more_measurements_when_c_obs_smaller(estimation):
    for reading in ("once", "reopen"):
        _, m = _means(estimation, "c_obs", reading)
        assert np.all(np.diff(m) < 0), (reading, m)


@pytest.mark.xfail(strict=True, reason="the seed claims more measurements for larger Q; with its printed F, H, R, "
                   "P0, c_obs and epsilon the filter converges in fewer steps when Q is larger, so the rule stops "
                   "sooner (docs/estimation.md)")
def test_more_measurements_when_Q_larger(estimation):
    _, m = _means(estimation, "Q", "once")
    assert np.all(np.diff(m) > 0), m


def test_measured_Q_ordering_is_the_reverse(estimation):
    _, m = _means(estimation, "Q", "once")
    assert np.all(np.diff(m) < 0), m


def test_schedule_is_the_same_in_every_run(estimation):
    ex = estimation.examples[(0, "once")]
    assert ex.measured[0] == False
    assert estimation.table["first_stop"][0] == ex.first_stop
    assert len(estimation.table) == 2 * len(SEED_ESTIMATION)


# -- the 10-cell problem ------------------------------------------------------------------


def test_integrated_study_small():
    st = run_integrated_study(20, 1, steps=150, kappas=(0.06,), ce1s=(0.16, 1.0))
    t = st.table
    assert len(t) == 2 and t["kappa"][0] == 0.06 and t["c_e1"][0] == 0.16  # the seed's setting first
    assert t["accepted"][0] == 0  # the seed's costs never accept an estimate
    assert t["accepted"][1] > 0 and t["all_decided_frac"][1] > 0.5  # c_e(1) = 1: estimates accepted
    assert "10-cell" in st.to_markdown()


# -- commands -------------------------------------------------------------------------------


def test_cli_detection_writes_table(tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert main(["study", "detection", "--runs", "200", "--seed", "2", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Tables 6.1-6.3" in text and "31.77" in text
    t = Table.read_csv(out)
    assert len(t) == 9 and t["runs"][0] == 200
    assert main(["study", "detection", "--runs", "200", "-o", str(out)]) == 2  # exists
    assert main(["study", "detection", "--runs", "200", "-o", str(out), "--overwrite"]) == 0


@pytest.mark.parametrize("argv", [
    ["study", "detection", "--runs", "0"],
    ["study", "detection", "--seed", "-1"],
    ["study", "estimation", "--steps", "0"],
    ["study", "integrated", "--kappa", "a,b"],
    ["study", "integrated", "--ce1", "-1"],
    ["study", "estimation", "--figures", "/nonexistent/dir"],
    ["study", "detection", "-o", "/nonexistent/dir/t.csv"],
])
def test_cli_bad_input_exits_2(argv, capsys):
    assert main(argv) == 2
    assert "ssa-sim: error:" in capsys.readouterr().err


def test_cli_estimation_with_figures(tmp_path, capsys):
    assert main(["study", "estimation", "--runs", "50", "--steps", "20", "--figures", str(tmp_path),
                 "-o", str(tmp_path / "e.csv")]) == 0
    assert sorted(p.name for p in tmp_path.glob("fig6_*.png")) == ["fig6_2.png", "fig6_3.png", "fig6_4.png"]
    assert "agrees with the seed" in capsys.readouterr().out
    # a second run refuses to replace the figures (as -o refuses the table) unless --overwrite
    before = {p.name: p.read_bytes() for p in tmp_path.glob("fig6_*.png")}
    assert main(["study", "estimation", "--runs", "50", "--steps", "20", "--figures", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "ssa-sim: error: --figures: " in err and "fig6_2.png' exists; give --overwrite" in err, err
    assert {p.name: p.read_bytes() for p in tmp_path.glob("fig6_*.png")} == before
    assert main(["study", "estimation", "--runs", "50", "--steps", "20", "--figures", str(tmp_path),
                 "--overwrite"]) == 0


def test_cli_integrated(tmp_path, capsys):
    assert main(["study", "integrated", "--runs", "5", "--steps", "60", "--kappa", "0.06", "--ce1", "0.16,1",
                 "-o", str(tmp_path / "i.csv")]) == 0
    assert len(Table.read_csv(tmp_path / "i.csv")) == 2


@pytest.mark.slow
def test_cli_integrated_with_figures(tmp_path, capsys):
    assert main(["study", "integrated", "--runs", "5", "--steps", "60", "--kappa", "0.06", "--ce1", "0.16,1",
                 "--figures", str(tmp_path), "-o", str(tmp_path / "i.csv")]) == 0
    names = {p.name for p in tmp_path.glob("*.png")}
    from ssa.study.chapter6.figures import INTEGRATED_FIGURES

    assert names == set(INTEGRATED_FIGURES)  # the names the CLI checks before it runs
    assert main(["study", "integrated", "--runs", "5", "--steps", "60", "--kappa", "0.06", "--ce1", "0.16,1",
                 "--figures", str(tmp_path)]) == 2
    assert len(Table.read_csv(tmp_path / "i.csv")) == 2


def test_detection_with_too_few_runs_for_two_samples_says_n_a_and_keeps_intervals_in_0_1():
    """50 runs cannot give two 30-run samples: the range is 'n/a', never 'nan-nan **outside**';
    E[p_hat]'s interval stays a probability's."""
    from ssa.study.chapter6 import run_detection_study

    study = run_detection_study(50, 0)
    text = study.to_markdown()
    assert "nan" not in text and "**outside**" not in text and "n/a" in text
    assert "(n/a: fewer than 2 x 30 runs)" in text
    t = study.table
    assert np.all(np.asarray(t["mean_p_hat_lo"]) >= 0.0) and np.all(np.asarray(t["mean_p_hat_hi"]) <= 1.0)
    assert np.all(np.asarray(t["mean_p_hat_lo"]) <= np.asarray(t["mean_p_hat"]))
    assert np.all(np.asarray(t["mean_p_hat"]) <= np.asarray(t["mean_p_hat_hi"]))
