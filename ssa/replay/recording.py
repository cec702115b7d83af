"""The :class:`Recording` reader: open an ssa-sim MCAP recording and query it by index.

:func:`open_recording` checks the path and opens the MCAP index; :class:`Recording`
joins the opening and index (:mod:`ssa.replay.index`), the belief rebuilding
(:mod:`ssa.replay.rebuild`), the queries (:mod:`ssa.replay.queries`) and the summaries
(:mod:`ssa.replay.summaries`). See :mod:`ssa.replay` for the API.
"""

from __future__ import annotations

import os
from pathlib import Path

from ssa.io.mcap_reader import McapFile, McapFormatError
from ssa.replay.index import (
    DAMAGE, PER_STEP_TOPICS, STATUSES, SUPPORTED_FORMATS, RecordingError, RecordingIndex, RecordingWarning, describe,
)
from ssa.replay.queries import Queries
from ssa.replay.rebuild import BeliefMaps
from ssa.replay.summaries import Summaries

__all__ = ["PER_STEP_TOPICS", "STATUSES", "SUPPORTED_FORMATS", "Recording", "RecordingError", "RecordingWarning",
           "open_recording"]


def open_recording(path: str | os.PathLike) -> Recording:
    """Open an ssa-sim recording for replay.

    Raises :class:`RecordingError` (an ``InputError``) for a missing file, a directory,
    a file that is not MCAP, an MCAP file from another program (no ``ssa-sim`` metadata,
    or channels with other schemas), an unsupported recording format, or a damaged
    index. A truncated file (a killed run: no summary/footer) opens with a
    :class:`RecordingWarning` naming the steps that were readable.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise RecordingError(f"path: {path!r}; expected a path to an ssa-sim recording (.mcap file)")
    if not os.fspath(path).strip():
        raise RecordingError(f"path: {os.fspath(path)!r} is empty; expected a path to an ssa-sim recording")
    p = Path(path)
    if not p.exists():
        raise RecordingError(f"{p}: no such file")
    if p.is_dir():
        raise RecordingError(f"{p}: is a directory; expected an ssa-sim recording (.mcap file)")
    if not p.is_file():  # a pipe or a device: opening would block, reading might never end
        raise RecordingError(f"{p}: not a regular file (a pipe or a device); expected an ssa-sim recording "
                             "(.mcap file)")
    try:
        mf = McapFile(p)
    except McapFormatError as exc:
        raise RecordingError(f"{p}: {exc}") from None
    except DAMAGE as exc:
        raise RecordingError(f"{p}: damaged MCAP file ({describe(exc)})") from None
    except PermissionError:
        raise RecordingError(f"{p}: permission denied") from None
    except OSError as exc:
        raise RecordingError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    try:
        return Recording(p, mf)
    except BaseException:
        mf.close()
        raise


class Recording(Summaries, Queries, BeliefMaps, RecordingIndex):
    """An open ssa-sim recording. Use :func:`open_recording`; close with :meth:`close` or ``with``.

    Static facts are attributes (see :mod:`ssa.replay` for the list); per-step data
    comes from the query methods, which cache what they decode.
    """
