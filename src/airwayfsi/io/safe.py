"""Where results may go: airwayfsi replaces only what it wrote, and writes all or nothing.

A result directory carries the marker file :data:`MARKER`, written first. ``--out DIR``
(:func:`check_output_directory`) may name

* a path that does not exist (it is created, with its parents);
* an empty directory;
* a directory holding the marker (an earlier result: it is replaced);
* with ``force``, any other directory — never the directory of an input, nor one above it.

A file, a symbolic link, an input's directory, or a place that cannot be written is refused
with :class:`~airwayfsi.errors.OutputError` (exit 2) naming the path, before any computation.

:func:`atomic_directory` writes into a temporary sibling ``.NAME.PID.XXXX.tmp`` (marker first)
and renames it into place when complete; on failure it is removed. A run killed while writing
leaves that sibling behind: the next run to the same place removes such leftovers when they
hold the marker and the process that made them is gone. Directories and files are created
with the user's umask.

Files written by ``init`` (case files, example profiles) follow the same rule for one file
(:func:`check_case_file`): an existing file is replaced only with ``force`` and only if airwayfsi
wrote it (its first line begins with :data:`OWN_FILE_PREFIX`).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from .._version import __version__
from ..errors import OutputError

#: The marker file of every result directory airwayfsi writes.
MARKER = ".airwayfsi-result"
#: How the first line of every file ``airwayfsi init`` writes begins (case files, profiles).
OWN_FILE_PREFIX = "# airwayfsi "


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _is_result(directory: Path) -> bool:
    marker = directory / MARKER
    try:
        return marker.is_file() and marker.read_text(encoding="utf-8").startswith("airwayfsi")
    except (OSError, UnicodeDecodeError):
        return False


def _existing_ancestor(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_writable(parent: Path, what: str) -> None:
    """The nearest existing ancestor of ``parent`` must be a directory we can create in."""
    base = _existing_ancestor(parent)
    if not base.is_dir():
        raise OutputError(f"{what}: {base} is a file, so {parent} cannot be a directory")
    try:
        probe = tempfile.mkdtemp(prefix=".airwayfsi-probe-", dir=base)
        os.rmdir(probe)
    except OSError as err:
        raise OutputError(f"{what}: cannot write in {base} ({err.strerror})") from None


def check_output_directory(out: str | Path, inputs: Sequence[str | Path] = (),
                           force: bool = False, what: str = "--out") -> Path:
    """Raise :class:`OutputError` unless ``out`` may be written as a result directory; see the
    module docstring. Returns the path. Writes nothing (a probe directory is made and removed).
    """
    target = Path(out)
    resolved = target.resolve()
    for given in inputs:
        inp = Path(given).resolve()
        if inp == resolved or resolved in inp.parents:
            raise OutputError(f"{what} {target}: it holds the input {given}; airwayfsi does not "
                              "replace the directory of its own input (choose another path)")
    if target.is_symlink():
        raise OutputError(f"{what} {target} is a symbolic link; give a directory path")
    if target.exists():
        if not target.is_dir():
            raise OutputError(f"{what} {target} is a file, not a result directory; give the "
                              "path of a directory")
        if any(target.iterdir()) and not _is_result(target) and not force:
            raise OutputError(
                f"{what} {target} is a directory that airwayfsi did not write (no {MARKER}); "
                "choose another path, empty it, or give --force to replace it")
    _check_writable(target.parent, f"{what} {target}")
    return target


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(out: str | Path) -> list[Path]:
    """Remove the leftovers of interrupted writes to ``out`` (``.NAME.PID.*.tmp`` and
    ``.NAME.old-PID``) that hold the marker and whose process is gone; returns them."""
    target = Path(out)
    parent = target.parent
    removed: list[Path] = []
    if not parent.is_dir():
        return removed
    for p in parent.glob(f".{target.name}.*"):
        rest = p.name[len(target.name) + 2:]
        if rest.startswith("old-"):
            pid_text = rest[4:]
        elif rest.endswith(".tmp"):
            pid_text = rest.split(".")[0]
        else:
            continue
        if not (pid_text.isdigit() and p.is_dir() and not p.is_symlink() and _is_result(p)):
            continue
        if _alive(int(pid_text)) and int(pid_text) != os.getpid():
            continue
        shutil.rmtree(p, ignore_errors=True)
        removed.append(p)
    return removed


@contextmanager
def atomic_directory(out: str | Path, inputs: Sequence[str | Path] = (),
                     force: bool = False) -> Iterator[Path]:
    """Yield a temporary directory (holding the marker) that replaces ``out`` when the block
    succeeds; raises :class:`OutputError` first if ``out`` may not be written."""
    target = check_output_directory(out, inputs, force)
    remove_stale_temporaries(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.{os.getpid()}.", suffix=".tmp",
                                dir=target.parent))
    try:
        tmp.chmod(0o777 & ~_umask())
        (tmp / MARKER).write_text(f"airwayfsi {__version__} result directory\n",
                                  encoding="utf-8")
        yield tmp
        check_output_directory(target, inputs, force)  # nothing changed it meanwhile
        if target.exists():
            old = target.with_name(f".{target.name}.old-{os.getpid()}")
            target.rename(old)
            tmp.rename(target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def check_case_file(path: str | Path, force: bool = False) -> Path:
    """Raise :class:`OutputError` unless a case file (or example profile) may be written at
    ``path``: a new file, or (with ``force``) an existing one airwayfsi wrote; never a
    directory or another file."""
    target = Path(path)
    if target.is_dir():
        raise OutputError(f"--out {target} is a directory; give the path of the case file to "
                          "write (e.g. DIR/case.toml)")
    if target.exists() or target.is_symlink():
        if not force:
            raise OutputError(f"{target} exists; use --force to overwrite")
        try:
            first = target.read_text(encoding="utf-8").split("\n", 1)[0]
        except (OSError, UnicodeDecodeError):
            first = ""
        if target.is_symlink() or not first.startswith(OWN_FILE_PREFIX):
            raise OutputError(f"{target} was not written by airwayfsi init (its first line does "
                              f"not begin with {OWN_FILE_PREFIX!r}); airwayfsi does not replace it")
    _check_writable(target.parent, f"--out {target}")
    return target


def write_case_file(path: str | Path, text: str, force: bool = False) -> Path:
    """Write a case file atomically after :func:`check_case_file`."""
    target = check_case_file(path, force)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target
