"""Output files: checks of user-given paths, done before any work so bad input leaves no
file, and the one way every command writes a file: under a hidden temporary name beside
it (``.<name>.<pid>.partial``), renamed over the target only when complete, removed on
any error, so an existing file is never half-replaced."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Iterator

from ssa.errors import InputError

#: how a user allows replacing an existing output: the CLI's flag, the library's argument
OVERWRITE_HINT = "give --overwrite (overwrite=True in Python) to replace it"


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether paths ``a`` and ``b`` name one file (hard links and symlinks included)."""
    try:
        return os.path.samefile(a, b)
    except OSError:  # one does not exist (yet): compare what they would resolve to
        return Path(a).resolve() == Path(b).resolve()


def check_output_file(path: str | os.PathLike, flag: str, *, suffixes: tuple[str, ...] = (),
                      writable: bool = True, inputs: tuple[str | os.PathLike, ...] = (),
                      overwrite: bool = False) -> Path:
    """``path`` as a Path, or InputError naming ``flag`` if it cannot be written as a file.

    Refused: one of the command's own ``inputs`` (writing would destroy what is being
    read), a suffix not in ``suffixes`` (lower-cased; any suffix when empty), an existing
    directory or other non-regular file (a device such as /dev/full, a pipe), an existing
    file unless ``overwrite``, a parent directory that does not exist, and (``writable``)
    one where the temporary file cannot be created (read-only, /proc or /sys, a name too
    long): that is tried, and the trial file removed. The message shows the path as the
    user gave it.
    """
    p = Path(path)
    shown = repr(path) if isinstance(path, str) else repr(str(path))
    if isinstance(path, str) and path.endswith(("/", os.sep)):  # Path() drops the slash that says "a directory"
        raise InputError(f"{flag}: {shown} names a directory; expected a file name")
    try:
        _check_output_file(p, shown, flag, suffixes, writable, inputs, overwrite)
    except OSError as exc:  # a name too long, a loop of links, /proc or /sys, a read-only file system
        raise InputError(f"{flag}: {shown} cannot be written: {exc.strerror or exc}") from None
    return p


def _check_output_file(p: Path, shown: str, flag: str, suffixes, writable: bool, inputs, overwrite: bool) -> None:
    for src in inputs:
        if same_file(p, src):
            raise InputError(f"{flag}: {shown} is the input file {str(src)!r}; expected another path")
    if p.is_dir():
        raise InputError(f"{flag}: {shown} is a directory; expected a file name")
    if p.exists() and not p.is_file():
        raise InputError(f"{flag}: {shown} is not a regular file (a device or a pipe); expected a file name")
    if suffixes and p.suffix.lower() not in suffixes:
        raise InputError(f"{flag}: {shown}: expected a file name ending in {' or '.join(suffixes)}")
    if not overwrite and (p.exists() or p.is_symlink()):
        raise InputError(f"{flag}: {shown} exists; {OVERWRITE_HINT}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{flag}: {shown}: directory {str(parent)!r} does not exist")
    if writable and not os.access(parent, os.W_OK):
        raise InputError(f"{flag}: {shown}: directory {str(parent)!r} is not writable")
    if writable:  # try it: the caller's OSError handler names what fails
        trial = partial_path(p)
        trial.unlink(missing_ok=True)
        with open(trial, "xb"):
            pass
        trial.unlink(missing_ok=True)


def check_data_output(path: str | os.PathLike, flag: str = "path", *, overwrite: bool = False) -> Path:
    """``path`` for a data file derived from recordings (CSV, Parquet, a figure), checked as
    :func:`check_output_file` does, and refused, even with ``overwrite``, where it is an
    MCAP file: a table written there would destroy a recording (a query's own source)."""
    from ssa.io.mcap_records import starts_with_magic

    shown = os.fspath(path) if isinstance(path, (str, os.PathLike)) else path
    if not isinstance(shown, str):
        raise InputError(f"{flag}: {shown!r}; expected a file name")
    if not shown.strip():
        raise InputError(f"{flag}: {shown!r} is empty; expected a file name")
    try:
        recording = Path(path).is_file() and starts_with_magic(path)
    except OSError:  # unreadable: check_output_file says what is wrong with it
        recording = False
    if recording:
        raise InputError(f"{flag}: {shown!r} is an MCAP recording; expected another file name (a data file "
                         "never replaces a recording)")
    return check_output_file(path, flag, writable=False, overwrite=overwrite)


def partial_path(path: str | os.PathLike, pid: int | None = None) -> Path:
    """The hidden temporary file beside ``path`` that this process (or ``pid``) writes it to."""
    p = Path(path)
    return p.with_name(f".{p.name}.{os.getpid() if pid is None else pid}.partial")


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, *, keep_suffix: bool = False) -> Iterator[Path]:
    """Yield a temporary path to write ``path``'s content to; on a clean exit it replaces
    ``path`` (the usual permissions of a new file, umask applied), on any error it is
    removed and ``path`` is left as it was. A stale temporary file of this process id
    (a previous run that was killed) is replaced. ``keep_suffix``: the temporary name
    ends with ``path``'s suffix too, for writers that pick a format by it."""
    tmp = partial_path(path)
    if keep_suffix:
        tmp = tmp.with_name(tmp.name + Path(path).suffix)
    tmp.unlink(missing_ok=True)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` through :func:`atomic_output` (no half file, ever)."""
    with atomic_output(path) as tmp, open(tmp, "xb") as fh:
        fh.write(data)
