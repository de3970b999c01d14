"""A process pool whose worker died refuses the next submit (``BrokenProcessPool`` raised by
``submit`` itself, before ``wait`` has seen the dead worker): the study settles what was in
flight, rebuilds the pool and goes on, with the same table as a serial run."""

from __future__ import annotations

from concurrent.futures.process import BrokenProcessPool

import pandas as pd

from quadlaw import studies
from quadlaw.studies.executors import SerialExecutor

from test_studies import STUDY


class RefusesOnce(SerialExecutor):
    """Serial, but its second submit raises as a broken process pool's would."""

    def __init__(self) -> None:
        self.submits = 0

    def submit(self, fn, /, *args, **kwargs):
        self.submits += 1
        if self.submits == 2:
            raise BrokenProcessPool("A child process terminated abruptly")
        return super().submit(fn, *args, **kwargs)


def test_a_refused_submit_is_resubmitted(tmp_path):
    (tmp_path / "study.toml").write_text(STUDY)
    reference = studies.montecarlo(tmp_path / "study.toml", tmp_path / "serial", executor="serial", figures=False)
    executor = RefusesOnce()
    mc = studies.montecarlo(tmp_path / "study.toml", tmp_path / "o", executor=executor, figures=False)
    assert executor.submits > 2
    pd.testing.assert_frame_equal(reference.frame.reset_index(drop=True), mc.frame.reset_index(drop=True),
                                  check_exact=True)
