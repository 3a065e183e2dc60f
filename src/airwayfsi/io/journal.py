"""The journal of a running study: every finished point stored as it completes.

A study writing to ``OUT`` keeps its journal in the sibling file ``OUT.journal.jsonl``
(:func:`journal_path`): a first line with the study's signature (its grid, the resolved base
configuration and the package version), then one JSON line per finished point, flushed and
synced to disk when it is written. A study that is killed leaves the journal behind;
``--resume`` reads it back (:func:`read_journal`), refuses it if the signature differs (another
grid or configuration), and runs only the points not in it. When the results are written the
journal is removed. A journal airwayfsi did not write (no signature line) is never replaced
or removed.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from .._version import __version__
from ..errors import OutputError
from .safe import _umask

#: The first key of a journal's signature line.
JOURNAL_KIND = "airwayfsi-study-journal"


def journal_path(out: str | Path) -> Path:
    """``OUT.journal.jsonl`` next to the result directory ``OUT``."""
    p = Path(out)
    return p.with_name(p.name + ".journal.jsonl")


def _signature(grid: dict[str, list[Any]], config: dict[str, Any]) -> dict[str, Any]:
    return {"kind": JOURNAL_KIND, "version": __version__, "grid": grid, "config": config}


def _read_lines(path: Path) -> list[dict[str, Any]]:
    out = []
    with path.open(encoding="utf-8") as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                break  # a line cut short by a kill: the points before it stand
    return out


def _is_journal(lines: list[dict[str, Any]]) -> bool:
    return bool(lines) and lines[0].get("kind") == JOURNAL_KIND


class StudyJournal:
    """Append finished points (dicts) to a study's journal, one synced line each."""

    def __init__(self, path: Path, grid: dict[str, list[Any]], config: dict[str, Any],
                 resume: bool) -> None:
        self.path = path
        signature = json.loads(json.dumps(_signature(grid, config)))
        if path.exists():
            lines = _read_lines(path)
            if not _is_journal(lines):
                raise OutputError(f"{path} exists and is not a study journal airwayfsi wrote; "
                                  "move it away")
            if not resume:
                raise OutputError(f"{path} holds the points of an unfinished study: resume it "
                                  "with --resume, or remove the journal to start again")
            if lines[0] != signature:
                raise OutputError(f"{path} belongs to another study (its grid, configuration "
                                  "or airwayfsi version differ): it cannot be resumed")
            self.points = lines[1:]
            # rewrite without a torn last line, so that appends start on a clean line
            self._write_all([signature, *self.points])
        else:
            if resume:
                raise OutputError(f"--resume: there is no journal {path} to resume from")
            self.points = []
            path.parent.mkdir(parents=True, exist_ok=True)  # as the results will be
            self._write_all([signature])

    def _write_all(self, lines: list[dict[str, Any]]) -> None:
        # a fresh temporary name next to the journal (never a file someone else has there)
        fd, name = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp",
                                    dir=self.path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                for line in lines:
                    fh.write(json.dumps(line) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(name, 0o666 & ~_umask())
            os.replace(name, self.path)
        except BaseException:
            Path(name).unlink(missing_ok=True)
            raise

    def append(self, point: dict[str, Any]) -> None:
        """Store one finished point (synced to disk before returning)."""
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(json.dumps(point) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        self.points.append(point)

    def remove(self) -> None:
        """Delete the journal (the results are written)."""
        self.path.unlink(missing_ok=True)
