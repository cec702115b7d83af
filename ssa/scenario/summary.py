"""A short human-readable summary of a scenario (``ssa-sim validate``)."""

from __future__ import annotations

from orbits.constants import SIDEREAL_DAY


def describe(scenario) -> str:
    """Name, source, cells, sensors, objects and steps, one line each."""
    d, sim = scenario.domain, scenario.simulation
    n_space = sum(s.kind == "space" for s in scenario.sensors)
    n_ground = len(scenario.sensors) - n_space
    n_pop = sum(p.count for p in scenario.populations)
    objects = f"{scenario.n_objects} ({len(scenario.objects)} listed"
    objects += f", {n_pop} drawn from {len(scenario.populations)} population(s)" if scenario.populations else ""
    if scenario.catalogs:
        objects += f", {scenario.n_catalog_objects} from {len(scenario.catalogs)} catalog source(s)"
    objects += ")"
    lines = [
        f"scenario: {scenario.name} ({scenario.source})",
        f"cells:    {d.n_cells} ({d.ring_count} rings x {d.n_sectors} sectors, r {d.r_min:.6g}..{d.r_max:.6g} km)",
        f"sensors:  {len(scenario.sensors)} ({n_space} space, {n_ground} ground)",
        f"objects:  {objects}",
        f"steps:    {sim.n_steps} x {sim.step_s:g} s (duration {sim.duration:.10g} s = "
        f"{sim.duration / SIDEREAL_DAY:.4g} sidereal days, epoch {sim.epoch} UTC)",
        f"policy:   {_policy_text(scenario.decision)}, belief transition {scenario.belief.transition}",
    ]
    tr = scenario.tracking_config
    if tr.enabled or tr.looks_per_step is not None:
        budget = "unlimited looks" if tr.looks_per_step is None else f"{tr.looks_per_step} looks per step ({tr.allocation})"
        horizon = ", looks worth it one orbit ahead" if tr.enabled and tr.look_horizon == "orbit" else ""
        lines.append(f"tracking: {'on' if tr.enabled else 'off'}, {budget}{horizon}")
        if tr.enabled:  # each sensor's measurement noise (its kind's defaults unless set)
            import math

            groups: dict[str, list[str]] = {}
            for sn in scenario.sensors:
                r, b = sn.measurement_sigmas
                noise = ("angles only" if math.isinf(r) else f"range {r:g} km") + f", bearing {math.degrees(b):.3g} deg"
                groups.setdefault(noise, []).append(sn.display_name)
            lines.append("measure:  " + "; ".join(
                f"{noise} ({', '.join(names) if len(names) <= 4 else f'{len(names)} sensors'})"
                for noise, names in groups.items()))
    if scenario.overrides:
        from ssa.scenario.model import as_toml

        lines.append("overrides: " + ", ".join(f"{k}={as_toml(v)}" for k, v in scenario.overrides.items()))
    return "\n".join(lines)


def _policy_text(d) -> str:
    """'sequential, gamma 0.05[, completion entropy 0.02 nats][, J over the field of regard]' or
    'fixed-sample, 3 samples a cell, gamma 0.05'."""
    if d.policy == "fixed-sample":
        return f"fixed-sample, {d.samples} sample{'s' if d.samples != 1 else ''} a cell, gamma {d.gamma:g}"
    out = f"sequential, gamma {d.gamma:g}"
    if d.completion_entropy is not None:
        out += f", completion entropy {d.completion_entropy:g} nats"
    if d.j_scope is not None:
        out += f", J over the {'domain' if d.j_scope == 'domain' else 'field of regard'}"
    return out
