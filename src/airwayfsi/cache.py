"""On-disk cache of compliance operators.

A wall's compliance matrix ``C`` (``d = C p``) costs one factorised solve per fluid-grid node.
It depends only on the stiffness matrix, the constraints, the load operator and the sampling of
the wall displacement, so it is stored under a SHA-256 key of exactly those arrays
(:meth:`airwayfsi.coupling.FEWall.operator_key`): a changed mesh, material, element or boundary
condition changes the key and the operator is rebuilt. Each file carries the key and a checksum
of the matrix; a file that cannot be read, has the wrong key, shape or checksum is reported as
corrupted, rebuilt and overwritten. Files are written to a temporary name and renamed.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._types import FloatArray


def default_cache_dir() -> Path:
    """``$AIRWAYFSI_CACHE_DIR``, else ``$XDG_CACHE_HOME/airwayfsi``, else ``~/.cache/airwayfsi``."""
    env = os.environ.get("AIRWAYFSI_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "airwayfsi"


def _checksum(matrix: FloatArray) -> str:
    return hashlib.sha256(np.ascontiguousarray(matrix, dtype=np.float64).tobytes()).hexdigest()


@dataclass
class OperatorCache:
    """Compliance matrices on disk, with counters of what happened (for tests and reports)."""

    directory: Path
    hits: int = 0
    misses: int = 0
    corrupted: int = 0
    events: list[str] = field(default_factory=list)

    def path(self, key: str) -> Path:
        """File holding the operator for ``key``."""
        return self.directory / f"compliance-{key[:32]}.npz"

    def load(self, key: str, shape: tuple[int, int]) -> FloatArray | None:
        """The stored matrix of ``shape`` for ``key``, or None (missing or corrupted)."""
        p = self.path(key)
        if not p.exists():
            self.misses += 1
            self.events.append(f"miss {p.name}")
            return None
        try:
            with np.load(p, allow_pickle=False) as data:
                stored_key = str(data["key"])
                stored_sum = str(data["checksum"])
                matrix = np.array(data["matrix"], dtype=float)
        except Exception as err:  # noqa: BLE001 - any unreadable file counts as corrupted
            return self._corrupt(p, f"unreadable ({type(err).__name__})")
        if stored_key != key:
            return self._corrupt(p, "key mismatch")
        if matrix.shape != tuple(shape):
            return self._corrupt(p, f"shape {matrix.shape} != {tuple(shape)}")
        if _checksum(matrix) != stored_sum:
            return self._corrupt(p, "checksum mismatch")
        self.hits += 1
        self.events.append(f"hit {p.name}")
        return matrix

    def _corrupt(self, p: Path, why: str) -> FloatArray | None:
        self.corrupted += 1
        self.misses += 1
        self.events.append(f"corrupted {p.name}: {why}; rebuilding")
        return None

    def store(self, key: str, matrix: FloatArray) -> Path:
        """Write the matrix atomically; returns its path."""
        self.directory.mkdir(parents=True, exist_ok=True)
        p = self.path(key)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".npz", dir=self.directory)
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, key=np.array(key), checksum=np.array(_checksum(matrix)),
                         matrix=np.ascontiguousarray(matrix, dtype=np.float64))
            os.replace(tmp, p)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return p
