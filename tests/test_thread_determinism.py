"""The same batch gives the same bits on the serial path, on a pool of one thread and on a pool
of two: vehicles never interact and every random stream is per vehicle."""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import pytest

import quadlaw
from quadlaw.disturbances import BandLimitedRandomDelta
from quadlaw.references import Step
from quadlaw.sim import Measurement
from quadlaw.sim import _kernel as K

N, DURATION, DT = 24, 0.5, 2e-3  # 24 vehicles x 250 steps: above SERIAL_WORK, so the pool runs
SERIAL_WORK, POOL = K.SERIAL_WORK, K.ThreadPoolExecutor


def _fly():
    vehicle = quadlaw.preset("paper")
    factors = np.linspace(0.8, 1.2, N)
    return quadlaw.simulate(
        [vehicle.scaled(mass=f) for f in factors], "fl-pd", Step(end=(1.0, 0.5, 0.2)),
        BandLimitedRandomDelta(channel="x", amplitude=2.0), nominal=vehicle, duration=DURATION, dt=DT,
        measurement=Measurement(position_std=0.01, angle_std=0.002, velocity_std=0.02, rate_std=0.01, delay=0.004),
        seed=12345, save_every=5,
    )


def _arrays(result) -> dict[str, np.ndarray]:
    out = {f.name: getattr(result, f.name) for f in dataclasses.fields(result)
           if isinstance(getattr(result, f.name), np.ndarray)}
    out.update({f"metric_{k}": v for k, v in result.metrics.items()})
    return out


def _with_threads(monkeypatch, threads: int, serial: bool):
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", threads)
    monkeypatch.setattr(K, "_POOL", None)  # a pool of exactly `threads` workers
    monkeypatch.setattr(K, "SERIAL_WORK", 10**12 if serial else SERIAL_WORK)
    monkeypatch.setattr(K, "SERIAL_WORK_ONE", 10**12 if serial else 0)  # (a lone thread would run serially)
    used = []

    def spy(*args, **kwargs):
        used.append(kwargs.get("max_workers"))
        return POOL(*args, **kwargs)

    monkeypatch.setattr(K, "ThreadPoolExecutor", spy)
    try:
        return _arrays(_fly()), used
    finally:
        if K._POOL is not None:
            K._POOL[1].shutdown(wait=True)


def test_one_thread_two_threads_and_the_serial_path_are_bit_identical(monkeypatch):
    assert N * int(round(DURATION / DT)) > SERIAL_WORK
    serial, used_serial = _with_threads(monkeypatch, 1, serial=True)
    one, used_one = _with_threads(monkeypatch, 1, serial=False)
    two, used_two = _with_threads(monkeypatch, 2, serial=False)
    assert used_serial == [] and used_one == [1] and used_two == [2]  # the paths really taken
    assert np.isfinite(serial["final_state"]).all() and np.ptp(serial["final_state"][:, 0]) > 0
    for name, ref in serial.items():
        for other in (one, two):
            assert other[name].dtype == ref.dtype
            assert other[name].tobytes() == ref.tobytes(), name
