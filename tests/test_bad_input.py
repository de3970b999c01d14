"""Bad input to the simulator is refused before any work, with a message that names the field;
a run that would not fit in memory is refused, not killed; diverged vehicles report NaN."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import quadlaw
from quadlaw.references import Circle, Step
from quadlaw.sim import _kernel as K

CASES = [
    # (keyword arguments of simulate, message pattern)
    (dict(duration=1e308), r"duration / dt must be at most .* steps"),
    (dict(dt=5e-324), r"duration / dt must be at most .* steps"),
    (dict(dt=float("nan")), "dt must be finite"),
    (dict(duration=float("inf")), "duration must be finite"),
    (dict(control_rate=1e-300), "control_rate must give a control period of at most"),
    (dict(control_rate=-5.0), "control_rate must be > 0 Hz"),
    (dict(control_rate=333.0), "control_rate must divide the simulation rate"),
    (dict(save_every=10**30), "save_every must be <= "),
    (dict(save_every=1.5), "save_every must be an int >= 0"),
    (dict(save_every=True), "save_every must be an int >= 0"),
    (dict(n_vehicles=0), r"n_vehicles must be an int in \[1, "),
    (dict(n_vehicles=-3), r"n_vehicles must be an int in \[1, "),
    (dict(n_vehicles=2.5), r"n_vehicles must be an int in \[1, "),
    (dict(reference=Step(end=(1, 0, 0), rise_time=1e-80)), "derivative of x is not finite at t = 0 s"),
    (dict(reference=Circle(frequency=1e80)), "is not finite at t = 0 s"),
    (dict(reference=Step(end=(1e308, 0, 0), rise_time=1.0)), "is not finite"),
    (dict(controller=quadlaw.make_controller("fl-pd", omega_position=1e300)), "gains for vehicle 'paper' are not finite"),
    (dict(duration=10.0, n_vehicles=100_000, save_every=1), r"use save_every=0"),
    (dict(measurement=quadlaw.Measurement(delay=10.0), n_vehicles=200_000, duration=10.0, save_every=0),
     r"delay buffer .* a shorter measurement delay"),
    (dict(seed="abc"), "seed must be an int, a SeedSequence or a list of them"),
    (dict(initial_state=np.full(12, np.inf)), "initial_state must be finite"),
    (dict(actuators="jet"), "actuators must be one of ideal, rotors"),
]


@pytest.mark.parametrize("kwargs, match", CASES, ids=[c[1][:40] for c in CASES])
def test_refused_before_any_simulation(paper, monkeypatch, kwargs, match):
    def spy(*args, **kw):
        raise AssertionError("the kernel ran")

    monkeypatch.setattr(K, "run_batch", spy)
    kw = dict(kwargs)
    controller = kw.pop("controller", "fl-pd")
    reference = kw.pop("reference", "hover")
    kw.setdefault("duration", 1.0)
    with pytest.raises(quadlaw.ParameterError, match=match):
        quadlaw.simulate(paper, controller, reference, **kw)
    with pytest.raises(quadlaw.ParameterError, match=match):
        quadlaw.Simulation(paper, controller, reference, **kw)


MEMORY = textwrap.dedent(
    """
    import resource, quadlaw
    resource.setrlimit(resource.RLIMIT_AS, (4 * 2**30, 4 * 2**30))
    p = quadlaw.preset("paper")
    for kw in (dict(duration=10.0, n_vehicles=2_000, save_every=1), dict(duration=20000.0, save_every=1),
               dict(duration=1.0, n_vehicles=300_000, save_every=0, measurement=quadlaw.Measurement(delay=1.0))):
        try:
            quadlaw.simulate(p, "fl-pd", "hover", **kw)
            print("ran")
        except quadlaw.ParameterError as e:
            print("refused:", str(e).split(";")[0])
    """
)


def test_oversize_runs_are_refused_under_an_address_space_limit(tmp_path):
    """Under a 4 GiB RLIMIT_AS each oversize request is refused with a message, not killed."""
    script = tmp_path / "memory.py"
    script.write_text(MEMORY)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 3 and all(line.startswith("refused:") for line in lines), out.stdout
    assert "the address-space limit" in lines[0]


def test_memory_limit_override(paper, monkeypatch):
    monkeypatch.setenv("QUADLAW_MEMORY_LIMIT", "1M")
    with pytest.raises(quadlaw.ParameterError, match="QUADLAW_MEMORY_LIMIT allows 1.0 MiB"):
        quadlaw.simulate(paper, "fl-pd", "hover", duration=10.0)
    monkeypatch.setenv("QUADLAW_MEMORY_LIMIT", "lots")
    with pytest.raises(quadlaw.ParameterError, match="QUADLAW_MEMORY_LIMIT must be bytes"):
        quadlaw.simulate(paper, "fl-pd", "hover", duration=0.1)


def test_diverged_vehicles_report_nan_metrics(paper):
    """A diverged vehicle's tracking and effort metrics are NaN (never a partial mean); its
    counts keep their values up to the divergence; the others are untouched."""
    x0 = np.zeros((2, 12))
    x0[1, 9] = 100.0  # spun up in roll: tips over
    res = quadlaw.simulate(paper, "pid", Step(end=(1, 0, 0)), duration=1.0, initial_state=x0, save_every=0)
    assert list(res.status) == ["ok", "diverged"] and res.reason[1] == quadlaw.Reason.TILT
    for name, values in res.metrics.items():
        assert np.isfinite(values[0]), name
        if name in ("time_limited", "time_saturated", "n_limited"):
            assert np.isfinite(values[1]), name
        else:
            assert np.isnan(values[1]), name
    assert res.metrics["time_limited"][1] == pytest.approx(res.metrics["n_limited"][1] * 1e-3)
    assert 0 < res.t_diverged[1] < 1.0
