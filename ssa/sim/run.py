"""Run a scenario or a built world, with or without a recording: the one path that the
CLI, the facade (``ssa.simulate``) and the study engine all take."""

from __future__ import annotations

import os

from ssa.sim.build import build_world
from ssa.sim.loop import SimulationResult, simulate
from ssa.sim.summary import summary_dict
from ssa.sim.world import World

__all__ = ["record_world", "run_scenario"]


def record_world(world: World, run, path, *, progress: bool = False, should_stop=None,
                 summary: dict | None = None) -> SimulationResult:
    """Simulate ``world`` into a new recording at ``path`` (``run``: its RunInfo from ``build_world``).

    The file is written under a temporary name and renamed when closed; a run stopped by
    ``should_stop`` or KeyboardInterrupt is closed as interrupted. A run that raises
    anything else failed: its temporary file is removed, an existing file at ``path`` is
    left untouched, and the exception propagates. ``summary``: extra JSON-able entries
    for the stored run summary (e.g. a study's point and run).
    """
    from ssa.io.writer import Recorder

    with Recorder(path, run, flush_seconds=world.flush_seconds) as recorder:
        result = simulate(world, record=recorder, progress=progress, should_stop=should_stop)
        recorder.close(interrupted=result.interrupted, outcomes=result.outcomes,
                       summary={**summary_dict(result), **(summary or {})}, wall_time_s=result.wall_time_s)
    return result


def run_scenario(scenario, *, record=None, progress: bool = False, should_stop=None,
                 command_line: str = "ssa.simulate()", overwrite: bool = False) -> SimulationResult:
    """Run a scenario (a ``Scenario``, a path or built-in name, or a built ``World``).

    ``record``: None, a path for a new MCAP recording (see :func:`record_world`; a name
    ending in .mcap, not an existing file unless ``overwrite``: ``InputError`` naming
    ``record`` before the run starts), or an open :class:`~ssa.io.writer.Recorder` (the
    caller closes it). Returns a :class:`~ssa.sim.loop.SimulationResult`. Memory is flat
    in duration: no per-step maps are kept.
    """
    from ssa.io.writer import Recorder  # here: an unrecorded run never loads the writer
    from ssa.scenario.loading import as_scenario

    if not isinstance(scenario, (str, os.PathLike)):  # the type now; a path is read after the record check
        scenario = as_scenario(scenario, also=(World,), also_text="a World")

    if record is not None and not isinstance(record, Recorder):
        from ssa.io.files import check_output_file

        inputs = (scenario,) if isinstance(scenario, (str, os.PathLike)) and os.path.exists(scenario) else ()
        record = check_output_file(record, "record", suffixes=(".mcap",), writable=False, inputs=inputs,
                                   overwrite=overwrite)

    if isinstance(scenario, World):
        if record is not None and not isinstance(record, Recorder):
            raise ValueError("record: recording a World needs an open Recorder (a path needs a Scenario)")
        return simulate(scenario, record=record, progress=progress, should_stop=should_stop)
    world, run = build_world(as_scenario(scenario), command_line=command_line)
    if record is None or isinstance(record, Recorder):
        return simulate(world, record=record, progress=progress, should_stop=should_stop)
    return record_world(world, run, record, progress=progress, should_stop=should_stop)
