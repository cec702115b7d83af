"""Sequential detection with time-dependent decision costs (seed 6.2, (6.1)-(6.8)).

One binary cell, X = 1 if a process exists; p = P(X = 1); Bernoulli sensor with
P(Y = X) = beta. Prediction is the identity (6.1); the update is Bayes' rule (6.2).
After each look, the six one-look-ahead risks of
:func:`ssa.core.thresholds.one_look_ahead_detection_risks` ((6.3)-(6.8)) are compared:
stop and decide (tau = 0, wrong-decision cost c_d(0)) or look once more (tau = 1,
cost c_d(1) + c_obs). Observing is chosen iff the best tau = 1 risk is strictly below
the best tau = 0 risk; equivalently pi_L < p < pi_U with the thresholds of
:func:`ssa.core.thresholds.one_look_ahead_thresholds`.

Everything is vectorised over cells (or Monte Carlo runs): ``p``, ``beta`` and
``c_obs`` broadcast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ssa.core.checks import check_int, check_probability, check_scalar
from ssa.core.thresholds import one_look_ahead_detection_risks

__all__ = [
    "OBSERVE",
    "DetectionRuns",
    "bayes_update",
    "detection_decision",
    "detection_risks",
    "run_sequential_detection",
]

#: decision code for "take one more look"; 0 and 1 are the accepted hypotheses
OBSERVE = -1


def bayes_update(p, y, beta) -> np.ndarray:
    """Posterior P(X = 1 | Y = y) (6.2) from the predicted ``p``; ``y`` in {0, 1}; broadcast."""
    p = check_probability("p", p)
    b = check_probability("beta", beta)
    y = np.asarray(y)
    if not np.all((y == 0) | (y == 1)):
        raise ValueError(f"y must be 0 or 1; got {y.tolist() if y.size <= 8 else 'other values'}")
    like1 = np.where(y == 1, b, 1.0 - b)  # P(Y = y | X = 1)
    like0 = np.where(y == 1, 1.0 - b, b)  # P(Y = y | X = 0)
    num = like1 * p
    den = num + like0 * (1.0 - p)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), p)


def detection_risks(p, beta, c_obs, c_d=(1.0, 0.3)) -> np.ndarray:
    """The six risks (6.3)-(6.8) (..., 6), with ``beta`` and ``c_obs`` broadcast against ``p``.

    Built from :func:`ssa.core.thresholds.one_look_ahead_detection_risks` (which takes one
    beta and one c_obs): its columns 0-3 do not depend on beta, and (6.7), (6.8) equal
    (6.6), (6.5) evaluated at p = beta, so a second call at p = beta gives them for every
    cell; c_obs is added to the four tau = 1 columns.
    """
    p = check_probability("p", p)
    b = check_probability("beta", beta)
    c = np.asarray(c_obs, dtype=np.float64)
    if not np.all(np.isfinite(c)) or np.any(c < 0):
        raise ValueError("c_obs must be finite and >= 0")
    p, b, c = np.broadcast_arrays(p, b, c)
    if np.ndim(c_d) != 1 or len(c_d) != 2:
        raise ValueError(f"c_d must be a pair (c_d(0), c_d(1)) of decision costs; got {c_d!r}")
    c_d0, c_d1 = check_scalar("c_d[0]", c_d[0]), check_scalar("c_d[1]", c_d[1])
    at_p = one_look_ahead_detection_risks(p, 0.5, 0.0, c_d0, c_d1)
    at_b = one_look_ahead_detection_risks(b, 0.5, 0.0, c_d0, c_d1)
    out = np.concatenate([at_p[..., :4], at_b[..., 3:4], at_b[..., 2:3]], axis=-1)
    out[..., 2:] += c[..., None]
    return out


def detection_decision(p, beta, c_obs, c_d=(1.0, 0.3)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(decision, r_stop, r_look) (...,): decision OBSERVE (-1), 0 or 1; r_stop the best
    tau = 0 risk (decide argmin), r_look the best tau = 1 risk. Observe iff r_look < r_stop."""
    r = detection_risks(p, beta, c_obs, c_d)
    r_stop = r[..., :2].min(axis=-1)
    r_look = r[..., 2:].min(axis=-1)
    dec = np.where(r_look < r_stop, OBSERVE, np.argmin(r[..., :2], axis=-1)).astype(np.int8)
    return dec, r_stop, r_look


@dataclass
class DetectionRuns:
    """Outcome of R independent runs of the single-cell rule (arrays of shape (R,))."""

    decision: np.ndarray  # int8: 0, 1, or OBSERVE if undecided at max_steps
    p_hat: np.ndarray  # P(X = 1) when the run stopped
    observations: np.ndarray  # int64 looks taken
    true_x: int

    @property
    def missed(self) -> np.ndarray:
        """True where X = 1 and the rule decided 0 (a missed detection)."""
        return (self.decision == 0) & (self.true_x == 1)


def run_sequential_detection(prior: float, beta: float, c_obs: float, runs: int, rng: np.random.Generator, *,
                             c_d=(1.0, 0.3), true_x: int = 1, max_steps: int = 100_000) -> DetectionRuns:
    """R runs of seed 6.2.2.3: start from ``prior`` = p_bar_0, decide or look, repeat.

    The rule is applied before every look (so a prior outside (pi_L, pi_U) is decided
    with no look). Looks are Bernoulli: Y = X with probability beta. All runs advance
    together (vectorised); a run still undecided after ``max_steps`` looks keeps
    decision OBSERVE.
    """
    runs = check_int("runs", runs, 1)
    max_steps = check_int("max_steps", max_steps, 0)
    prior, beta = float(check_probability("prior", prior)), float(check_probability("beta", beta))
    if true_x not in (0, 1):
        raise ValueError(f"true_x must be 0 or 1; got {true_x!r}")
    p = np.full(runs, float(prior))
    decision = np.full(runs, OBSERVE, dtype=np.int8)
    nobs = np.zeros(runs, dtype=np.int64)
    active = np.arange(runs)
    for _ in range(max_steps + 1):
        dec, _, _ = detection_decision(p[active], beta, c_obs, c_d)
        done = dec != OBSERVE
        decision[active[done]] = dec[done]
        active = active[~done]
        if active.size == 0 or nobs[active[0]] >= max_steps:
            break
        correct = rng.random(active.size) < beta
        y = np.where(correct, true_x, 1 - true_x)
        p[active] = bayes_update(p[active], y, beta)
        nobs[active] += 1
    return DetectionRuns(decision=decision, p_hat=p, observations=nobs, true_x=true_x)
