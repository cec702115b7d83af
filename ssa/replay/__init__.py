"""Replay and analysis of ssa-sim recordings (MCAP files written by ``ssa.io.writer``).

Opening reads only the MCAP index (summary section and per-chunk message indexes; for
a killed run's file, the top-level record headers), the metadata and the static topics.
Every query then seeks to the messages it needs: a belief map at a step costs the
nearest keyframe and the changes since, whatever the file size. Docs: ``docs/replay.md``.

    from ssa.replay import open_recording, Recording, RecordingError, RecordingWarning

    rec = open_recording("run.mcap")   # RecordingError (an InputError) if missing/not MCAP/foreign/damaged;
                                       # a truncated file opens with a RecordingWarning (steps readable)

Static facts (attributes)
    path, status ("completed" | "interrupted" | "failed" | "truncated"; "unknown" for a
    finished file without the ssa-sim result record), truncated (bool), metadata
    (dict[str, str], the ``ssa-sim`` record), result_metadata, scenario_text,
    scenario_table(name) (one parsed table of it, or None), scenario_name, version, seed (int | None)
    n_steps (steps present), steps (T,) int64 step numbers, step_s [s], t_s (T,) [s],
    epoch_ns (Unix ns of t = 0), time_span_s, n_steps_planned, keyframe_every, keyframe_steps
    n_cells (N), n_states (K), n_rings, n_sectors, r_inner_km / r_outer_km /
    theta_start_rad / theta_end_rad (N,) Earth-fixed cell bounds, prior (N, K)
    sensors: list[ssa.core.records.SensorInfo], sensor_ids (S,); objects:
    list[ssa.core.records.ObjectInfo], object_ids (No,), object_labels (No,) (1 = F, 2 = G)

Queries (each decodes only its topics and caches what it can)
    rec.belief(sensor_id, step) -> (N, K) float64, exactly the simulation's map after the step
    rec.beliefs(step, sensor_id=None) -> (S', N, K)
    rec.iter_beliefs(sensor_id=None, start=None, stop=None) -> (step, maps (S', N, K)) per step, one pass
    rec.cell_series(cell, sensor_id=None) -> CellSeries(cell, steps, t_s (T,), sensor_ids (S',),
        probabilities (S', T, K), entropy (S', T) [nats])
    rec.cell_series_batch(cells, sensor_id=None) -> {cell: CellSeries}, one pass for several cells
    rec.cell_activity(cell, sensor_id=None) -> CellActivity(cell, steps, t_s, sensor_ids, in_view (S', T) bool,
        looks (S', T) int8 (-1 no look), decision (S', T) int8 (-1 undecided))
    rec.cell_activity_batch(cells, sensor_id=None) -> {cell: CellActivity}
    rec.metrics() -> Metrics(steps, t_s (T,), sensor_ids (S,), arrays {name: (T, S)}, shared_cells (T,))
        names: J, c_obs, n_obs_step, n_obs_total, n_fused_step, n_decided, missed, false, misclassified
    rec.decision_errors() -> {"missed", "false", "misclassified": (T, S)}
    rec.truth_tracks() -> Tracks(steps, t_s, ids (No,), labels (No,), r, v (No, T, 2) inertial, cells (No, T))
    rec.sensor_tracks() -> Tracks(steps, t_s, ids (S,), kinds, r, v (S, T, 2) inertial)
    rec.earth_angle() -> (T,) [rad]
    rec.step_view(step) -> StepView (fields_of_regard, observed, links (P, 2), decisions, changed,
        sensor_r, object_ids/labels/r/v/cells, shared_cells, metrics) at one step
    rec.object_outcomes(source="auto") -> list[ssa.core.records.ObjectOutcome] (id, label, first_view_s,
        first_correct_s, first_correct_sensor): /ssa/summary when present, else recomputed with the
        simulation's rule (ssa.core.outcomes)
    rec.first_correct_by_sensor() -> (No, S) [s], NaN never
    rec.verify() -> bytes checked: every chunk's CRC and every indexed message record (RecordingError at damage)
    rec.iter_records(decode=()) -> (channel, log_time, publish_time, sequence, data, message | None) for every
        message of the file in file order (checked; the topics in ``decode`` decoded); rec.channels (id ->
        ssa.io.mcap_reader.ChannelInfo), rec.metadata_records (name -> dict): a whole-file copy (Foxglove export)
    rec.summary() -> RunSummary (what ``ssa-sim replay FILE`` prints; ``format_summary``)
    Metrics / CellSeries / Tracks .to_csv(path): one header row with units, long format

Errors: bad arguments (unknown sensor id, cell or step out of range) raise
``ssa.errors.InputError`` (a ValueError) naming the value and the valid range; a damaged
file raises :class:`RecordingError` wherever the damage is found (chunks are CRC-checked
as they are read).
"""

from ssa.replay.recording import (
    PER_STEP_TOPICS, STATUSES, Recording, RecordingError, RecordingWarning, open_recording,
)
from ssa.replay.text import format_cell_series, format_summary
from ssa.replay.types import (
    METRIC_NAMES, CellActivity, CellSeries, Metrics, ObjectRow, RunSummary, SensorRow, StepView, Tracks,
)

__all__ = [
    "open_recording", "Recording", "RecordingError", "RecordingWarning", "CellSeries", "CellActivity", "Metrics",
    "Tracks",
    "StepView", "RunSummary", "SensorRow", "ObjectRow", "METRIC_NAMES", "PER_STEP_TOPICS", "STATUSES",
    "format_summary", "format_cell_series",
]
