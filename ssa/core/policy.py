"""The policies the simulator plugs in: what a sensor observes and what it declares.

A policy is anything with the :class:`Policy` protocol: ``evaluate(logp, likelihood,
n_obs, J) -> (observe, decided, decision)`` on M cells (``logp`` (M, K) normalised log
belief, ``n_obs`` (M,) looks absorbed, ``J`` the deciding sensor's uncertainty cost,
scalar or (M,)), with ``wants`` and ``decide`` as its two halves.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ssa.core.checks import check_cost, check_int, check_looks, check_scalar
from ssa.core.belief import entropy
from ssa.core.decision import StoppingRule

__all__ = ["Policy", "SequentialPolicy", "FixedSamplePolicy", "POLICIES", "make_policy"]


@runtime_checkable
class Policy(Protocol):
    """What the loop calls: one pass per sensor and likelihood group per step."""

    name: str

    def evaluate(self, logp, likelihood, n_obs, J) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(observe bool (M,), decided bool (M,), decision int64 (M,))."""
        ...

    def wants(self, logp, likelihood, n_obs, J) -> np.ndarray:
        """observe bool (M,)."""
        ...

    def decide(self, logp, likelihood, n_obs, J) -> tuple[np.ndarray, np.ndarray]:
        """(decided bool (M,), decision int64 (M,))."""
        ...


def _policy_inputs(logp, n_obs, J):
    logp = np.asarray(logp, dtype=np.float64)
    if logp.ndim != 2 or logp.shape[1] < 2:
        raise ValueError(f"logp must have shape (M, K) with K >= 2; got {logp.shape}")
    n_obs = np.asarray(n_obs)
    if n_obs.shape != logp.shape[:1] or (n_obs.size and n_obs.dtype.kind not in "iu"):
        raise ValueError(f"n_obs must be integers of shape {logp.shape[:1]}; got {n_obs.dtype} {n_obs.shape}")
    J = np.asarray(J, dtype=np.float64)
    if J.ndim == 0:
        J = float(J)
    elif J.shape != logp.shape[:1]:
        raise ValueError(f"J must be a scalar or of shape {logp.shape[:1]} (one per cell); got shape {J.shape}")
    if not np.all(np.isfinite(J)) or np.any(J < 0):
        raise ValueError(f"J must be finite and >= 0; got {J if np.ndim(J) == 0 else 'an array with such entries'!r}")
    return logp, n_obs, J


class SequentialPolicy:
    """The seed's risk-based sequential rule with c_obs = gamma * J (5.7, 5.17).

    ``wants``: observe the cells where looking beats stopping (docs/decision.md) and,
    with a ``completion_entropy`` H_c [nats], every cell whose entropy still exceeds H_c
    (the seed's completion criterion, 5.3.5.1 and 5.4.3: observing "is repeated until the
    uncertainty of the cell is within a small neighborhood of zero"). ``decide``: a cell
    is decided when the risk-based rule stops *and* its belief has absorbed at least one
    observation (a never-observed cell is "undecided" even if its prior alone says
    stop); the decision is the stop-now argmin (lowest index on ties). So the rule
    declares decisions and the criterion keeps the task open; decisions are re-evaluated
    every step, so a later look or fusion can replace a declared decision.

    ``j_scope``: what J in c_obs = gamma * J is taken over: ``"domain"`` (every cell,
    the seed's 5.17) or ``"field-of-regard"`` (the cells the sensor can see at that step,
    a variant beyond the seed: a sensor that sees few cells does not inherit the
    uncertainty of the cells it cannot see). The loop reads it.
    """

    name = "sequential"
    J_SCOPES = ("domain", "field-of-regard")

    def __init__(self, gamma: float = 0.05, max_obs: int = 4, cost=None, completion_entropy: float | None = None,
                 j_scope: str = "domain"):
        self.gamma = check_scalar("gamma", gamma)
        self.max_obs = check_looks("max_obs", max_obs)
        self.cost = None if cost is None else np.array(cost, dtype=np.float64)
        if self.cost is not None:
            check_cost(self.cost, self.cost.shape[0] if self.cost.ndim == 2 else -1)
        self.completion_entropy = None if completion_entropy is None else check_scalar(
            "completion_entropy", completion_entropy)
        if j_scope not in self.J_SCOPES:
            raise ValueError(f"j_scope must be one of {list(self.J_SCOPES)}; got {j_scope!r}")
        self.j_scope = j_scope
        self._rules: dict = {}  # likelihood bytes -> its StoppingRule (validated once)

    def __repr__(self):
        extra = "" if self.completion_entropy is None else f", completion_entropy={self.completion_entropy!r}"
        extra += "" if self.j_scope == "domain" else f", j_scope={self.j_scope!r}"
        cost = None if self.cost is None else self.cost.tolist()
        return f"SequentialPolicy(gamma={self.gamma!r}, max_obs={self.max_obs!r}, cost={cost!r}{extra})"

    def _rule(self, likelihood) -> StoppingRule:
        lik = np.asarray(likelihood, dtype=np.float64)
        key = (lik.shape, lik.tobytes())
        rule = self._rules.get(key)
        if rule is None:
            rule = self._rules[key] = StoppingRule(lik, cost=self.cost, max_obs=self.max_obs)
        return rule

    def _observe(self, logp, likelihood, J):
        return self._rule(likelihood).should_observe(np.exp(logp), self.gamma * J)

    def wants(self, logp, likelihood, n_obs, J) -> np.ndarray:
        """bool (M,): observe these cells this step. logp (M, K) normalised log belief.

        ``J``: the deciding sensor's uncertainty cost, a scalar or one per cell (M,) so
        cells of several sensors sharing one likelihood go in one call.
        """
        return self.evaluate(logp, likelihood, n_obs, J)[0]

    def decide(self, logp, likelihood, n_obs, J) -> tuple[np.ndarray, np.ndarray]:
        """(decided bool (M,), decision int64 (M,)) for the cells' current beliefs."""
        _, decided, decision = self.evaluate(logp, likelihood, n_obs, J)
        return decided, decision

    def evaluate(self, logp, likelihood, n_obs, J) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``wants`` and ``decide`` in one pass: (observe (M,), decided (M,), decision (M,))."""
        logp, n_obs, J = _policy_inputs(logp, n_obs, J)
        look, decision = self._observe(logp, likelihood, J)
        decided = (~look) & (n_obs > 0)
        if self.completion_entropy is not None:
            look = look | (entropy(logp) > self.completion_entropy)
        return look, decided, decision


class FixedSamplePolicy:
    """Classical fixed-sample MAP test (the seed's Table 5.2 comparison): L looks, then MAP.

    ``wants``: n_obs < samples. ``decide``: decided iff n_obs >= samples; decision the
    MAP state argmax_k P(X = k) (lowest index on ties).
    """

    name = "fixed-sample"

    def __init__(self, samples: int = 1):
        self.samples = check_int("samples", samples, 1)

    def __repr__(self):
        return f"FixedSamplePolicy(samples={self.samples!r})"

    def wants(self, logp, likelihood, n_obs, J) -> np.ndarray:
        logp, n_obs, J = _policy_inputs(logp, n_obs, J)
        return n_obs < self.samples

    def decide(self, logp, likelihood, n_obs, J) -> tuple[np.ndarray, np.ndarray]:
        logp, n_obs, J = _policy_inputs(logp, n_obs, J)
        return n_obs >= self.samples, np.argmax(logp, axis=1).astype(np.int64)

    def evaluate(self, logp, likelihood, n_obs, J) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``wants`` and ``decide`` in one pass: (observe (M,), decided (M,), decision (M,))."""
        decided, decision = self.decide(logp, likelihood, n_obs, J)
        return ~decided, decided, decision


POLICIES = {SequentialPolicy.name: SequentialPolicy, FixedSamplePolicy.name: FixedSamplePolicy}


def make_policy(name: str, **params):
    """Build a policy by name ("sequential" or "fixed-sample") with its parameters."""
    key = str(name).replace("_", "-")
    if key not in POLICIES:
        raise ValueError(f"policy name must be one of {sorted(POLICIES)}; got {name!r}")
    try:
        return POLICIES[key](**params)
    except TypeError as exc:
        raise ValueError(f"bad parameters for policy {key!r}: {exc}") from None
