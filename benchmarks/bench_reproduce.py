"""`airwayfsi reproduce` as on a fresh clone, stage by stage: wall and CPU time of each stage.

Run:  .venv/bin/python benchmarks/bench_reproduce.py [--repeats 1] [--blas-threads N]
      [--cold-numba] [--no-parallel]

Each repeat runs the whole default reproduction in a fresh Python process with an empty
operator cache (a new ``AIRWAYFSI_CACHE_DIR``) and a new numba cache (``NUMBA_CACHE_DIR``)
filled only by ``airwayfsi compile`` in a process before (untimed), the state of a fresh clone
after ``make install``; ``--cold-numba`` leaves the numba cache empty (the kernels are
compiled during the run, as before installation compiled them); ``--no-parallel`` runs it in
one process. It prints the wall and CPU time (s) of every stage (the time from one progress
message of :func:`airwayfsi.reproduce.reproduce` to the next, the import first, the report
last), their medians over the repeats, and the load average before and after.
``--blas-threads`` sets ``OPENBLAS_NUM_THREADS`` in the child (default: unset, the
environment's).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, sys, time
t0 = time.perf_counter(); c0 = time.process_time()
rows = []  # (stage, wall, CPU): a stage lasts from its progress message to the next
last = [t0, c0, "import"]
def progress(msg):
    t, c = time.perf_counter(), time.process_time()
    rows.append((last[2], t - last[0], c - last[1]))
    last[:] = [t, c, msg]
from airwayfsi.reproduce import ReproduceSettings, reproduce
reproduce(sys.argv[1], ReproduceSettings(parallel=sys.argv[2] == "1"), progress=progress,
          force=True)
progress("end")  # closes the last stage, the report
json.dump(rows, sys.stdout)
"""


def run_once(blas_threads: int | None, cold_numba: bool,
             parallel: bool = True) -> list[tuple[str, float, float]]:
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, AIRWAYFSI_CACHE_DIR=str(Path(tmp) / "operators"),
                   NUMBA_CACHE_DIR=str(Path(tmp) / "numba"))
        if blas_threads is not None:
            env["OPENBLAS_NUM_THREADS"] = str(blas_threads)
        if not cold_numba:  # what `make install` does
            subprocess.run([sys.executable, "-m", "airwayfsi", "compile"], env=env, check=True,
                           capture_output=True)
        out = subprocess.run([sys.executable, "-c", CHILD, str(Path(tmp) / "out"),
                              "1" if parallel else "0"], env=env,
                             check=True, capture_output=True, text=True).stdout
    return [(str(a), float(b), float(c)) for a, b, c in json.loads(out.splitlines()[-1])]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--blas-threads", type=int, default=None)
    ap.add_argument("--no-parallel", action="store_true",
                    help="one process (ReproduceSettings.parallel = False)")
    ap.add_argument("--cold-numba", action="store_true",
                    help="no `airwayfsi compile` before the run: the kernels compile in it")
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    runs = [run_once(args.blas_threads, args.cold_numba, not args.no_parallel)
            for _ in range(max(1, args.repeats))]
    load1 = os.getloadavg()[0]
    print(f"load average {load0:.1f} before, {load1:.1f} after; {len(runs)} run(s), "
          f"OPENBLAS_NUM_THREADS={args.blas_threads or os.environ.get('OPENBLAS_NUM_THREADS')}, "
          f"numba kernels {'compiled in the run' if args.cold_numba else 'compiled before'}")
    print("\n| stage | wall (s) | CPU (s) |\n|---|---|---|")
    for i, (name, _, _) in enumerate(runs[0]):
        wall = statistics.median(r[i][1] for r in runs)
        cpu = statistics.median(r[i][2] for r in runs)
        print(f"| {name} | {wall:.2f} | {cpu:.2f} |")
    wall = statistics.median(sum(x[1] for x in r) for r in runs)
    cpu = statistics.median(sum(x[2] for x in r) for r in runs)
    print(f"| total | {wall:.2f} | {cpu:.2f} |")


if __name__ == "__main__":
    main()
