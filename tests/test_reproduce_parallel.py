"""The reproduction's setup-as-built section in a second process: the same comparison as in
this one, what it raises raised here, and nothing left running when this one stops."""

from __future__ import annotations

import numpy as np
import pytest

from airwayfsi.reproduce import _start_setup
from airwayfsi.reproduce.runs import QUICK
from airwayfsi.reproduce.setup import setup_job

ARGS = ({"mesh": dict(QUICK.mesh)}, (1.0, 5.0, 20.0), False, False)


def test_the_second_process_gives_the_same_comparison() -> None:
    here = setup_job(*ARGS)
    job = _start_setup(ARGS)
    if job is None:
        pytest.skip("no second process on this machine (one CPU)")
    there = job.result()
    assert here.error == there.error == "" and here.result is not None
    assert there.result is not None
    assert [m for _, m in there.messages] == [m for _, m in here.messages]
    for a, b in zip(here.result.variants, there.result.variants, strict=True):
        assert a.label == b.label and a.outcomes == b.outcomes
        np.testing.assert_allclose(b.narrowing, a.narrowing, rtol=1e-12)
    assert there.result.effective_modulus_Pa == pytest.approx(here.result.effective_modulus_Pa,
                                                             rel=1e-12)


def test_what_the_second_process_raises_is_raised_here() -> None:
    job = _start_setup(({}, (1.0, 2.0), False, False))  # 5 Pa, the matching Δp, is missing
    if job is None:
        pytest.skip("no second process on this machine (one CPU)")
    with pytest.raises(ValueError, match="match_Pa = 5 Pa must be one of the pressure drops"):
        job.result()


def test_stopping_ends_the_second_process() -> None:
    job = _start_setup(({}, (1.0, 5.0, 600.0), True, True))  # the 3D tube: many seconds
    if job is None:
        pytest.skip("no second process on this machine (one CPU)")
    job.stop()
    assert not job._proc.is_alive() and job._proc.exitcode is not None
