"""Results: status and reason per vehicle, select/concat, raise_if_diverged, file formats."""

from __future__ import annotations

import json
import os
import tempfile

import numpy as np
import pytest

import quadlaw
from quadlaw import DivergedError, Reason, SimResult, Status
from quadlaw.references import Circle, Hover, Step
from quadlaw.sim import _kernel as K


@pytest.fixture(scope="module")
def mixed(paper):
    """Three vehicles with their own references: ok, diverged (distance), ok."""
    x0 = np.zeros((3, 12))
    x0[1, 0] = 9.9  # starts just inside a 10 m distance bound and is pushed out
    x0[1, 6] = 20.0
    refs = [Step(end=(0.5, 0, 0)), Hover(position=(9.9, 0, 0)), Circle()]
    return quadlaw.simulate(paper, "fl-pd", refs, duration=0.5, initial_state=x0, save_every=50,
                            bounds=quadlaw.DivergenceBounds(distance=10.0), seed=11)


@pytest.fixture(scope="module")
def shared(paper):
    return quadlaw.simulate(paper, "fl-pd", Step(end=(0.5, 0, 0)), duration=0.5, n_vehicles=4,
                            save_every=50, measurement=quadlaw.Measurement(position_std=0.01), seed=5)


def _same(a: SimResult, b: SimResult) -> None:
    for f in ("t", "state", "wrench_cmd", "wrench_applied", "rotor_speed", "attitude_cmd", "limit_flags",
              "reference", "final_state", "t_diverged", "spawn_keys", "reason"):
        x, y = getattr(a, f), getattr(b, f)
        assert (x is None) == (y is None), f
        if x is not None:
            assert x.shape == y.shape and np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f
    assert list(a.status) == list(b.status) and all(type(s) is Status for s in b.status)
    assert a.message == b.message and a.config == b.config and a.seed_entropy == b.seed_entropy
    assert a.metrics.keys() == b.metrics.keys()
    for k in a.metrics:
        assert np.array_equal(a.metrics[k], b.metrics[k], equal_nan=True), k


def test_status_is_a_str_enum_that_compares_as_before(mixed):
    s = mixed.status
    assert s[0] is Status.OK and s[1] is Status.DIVERGED
    assert s[0] == "ok" and list(s) == ["ok", "diverged", "ok"]
    assert np.array_equal(s == "ok", [True, False, True]) and np.array_equal(np.where(s == "diverged")[0], [1])
    assert json.dumps(list(s)) == '["ok", "diverged", "ok"]' and f"{s[1]}" == "diverged"
    assert np.array_equal(mixed.success, [True, False, True])


def test_reason_codes_are_the_kernels(mixed):
    for r in Reason:
        if r is not Reason.UNKNOWN:
            assert int(r) == getattr(K, f"REASON_{r.name}")
    assert mixed.reason.dtype == np.int64
    assert list(mixed.reason) == [Reason.NONE, Reason.DISTANCE, Reason.NONE]
    df = mixed.metrics_frame()
    assert list(df.columns[:4]) == ["vehicle", "status", "reason", "t_diverged"]
    assert list(df["reason"]) == ["none", "distance", "none"] and list(df["status"]) == ["ok", "diverged", "ok"]


@pytest.mark.parametrize("code", [r for r in Reason if r > 0])
def test_reason_is_read_back_from_every_message_text(code):
    from quadlaw.sim.result import REASON_TEXT, reason_from_message

    text = REASON_TEXT[code].format(tilt=85.0, cos_phi=0.05, speed=50.0, distance=1e3, crash_speed=2.0)
    assert reason_from_message(f"diverged at t = 1.234 s because {text}") is code
    assert reason_from_message("ok") is Reason.NONE
    assert reason_from_message("diverged because the battery ran out") is Reason.UNKNOWN


def test_select_takes_every_per_vehicle_part(mixed, shared):
    one = mixed.select(1)
    assert one.n_vehicles == 1 and one.config["n_vehicles"] == 1
    assert one.status[0] is Status.DIVERGED and one.reason[0] == Reason.DISTANCE
    assert one.reference.shape == (1,) + mixed.reference.shape[1:]  # per-vehicle stays per-vehicle
    assert np.array_equal(one.state[0], mixed.state[1], equal_nan=True)
    assert one.config["reference"] == [mixed.config["reference"][1]]
    assert one.seed_sequence(0).spawn_key == mixed.seed_sequence(1).spawn_key
    assert mixed.select(-1).message == [mixed.message[2]]
    assert mixed.select(mixed.diverged).message == [mixed.message[1]]
    assert mixed.select(slice(0, 3, 2)).config["reference"] == mixed.config["reference"][0::2]
    two = shared.select([3, 0])
    assert two.reference.shape == shared.reference.shape  # a shared reference stays shared
    assert np.array_equal(two.final_state, shared.final_state[[3, 0]])
    assert two.config["vehicle"] == ["paper"] and two.config["n_vehicles"] == 2
    assert shared.select(np.zeros(4, bool)).n_vehicles == 0


def test_a_selected_vehicle_replays_alone(paper, shared):
    one = shared.select(2)
    again = quadlaw.simulate(paper, "fl-pd", Step(end=(0.5, 0, 0)), duration=0.5, save_every=50,
                             measurement=quadlaw.Measurement(position_std=0.01), seed=[one.seed_sequence(0)])
    assert np.array_equal(again.final_state, one.final_state)


@pytest.mark.parametrize("which", ["mixed", "shared"])
def test_select_then_concat_round_trips_exactly(which, request):
    r = request.getfixturevalue(which)
    n = r.n_vehicles
    _same(r, SimResult.concat([r.select(slice(0, 1)), r.select(slice(1, n))]))
    _same(r, SimResult.concat([r.select(i) for i in range(n)]))
    perm = np.array([2, 0, 1])
    _same(r.select(perm), SimResult.concat([r.select(i) for i in perm]))


def test_concat_keeps_seeds_and_config_per_vehicle(paper, tmp_path):
    kw = {"duration": 0.5, "save_every": 50, "measurement": quadlaw.Measurement(position_std=0.01)}
    a = quadlaw.simulate(paper, "fl-pd", Hover(), n_vehicles=2, seed=1, **kw)
    b = quadlaw.simulate(paper, "pid", Circle(), seed=2, **kw)
    c = SimResult.concat([a, b])
    assert c.n_vehicles == 3 and c.config["n_vehicles"] == 3
    assert c.seed_entropy == (1, 1, 2) and c.seed_sequence(2).entropy == 2
    assert c.config["controller"] == ["fl-pd", "fl-pd", "pid"] and "controller" in c.config["per_vehicle"]
    assert c.reference.shape == (3,) + a.reference.shape  # different references: per vehicle
    assert c.config["dt"] == a.config["dt"]  # equal entries stay shared
    assert c.select(2).config["controller"] == ["pid"]
    _same(c, SimResult.concat([c.select([0, 1]), c.select(2)]))
    back = SimResult.load(c.save(tmp_path / "c"))
    _same(c, back)


def test_concat_names_what_differs(paper, shared):
    other = quadlaw.simulate(paper, "fl-pd", Hover(), duration=0.6, save_every=50)
    with pytest.raises(quadlaw.ParameterError, match="time grid t"):
        SimResult.concat([shared, other])
    bare = quadlaw.simulate(paper, "fl-pd", Hover(), duration=0.5, save_every=0)
    bare_rotors = quadlaw.simulate(paper, "fl-pd", Hover(), duration=0.5, save_every=0)
    SimResult.concat([bare, bare_rotors])
    rot = quadlaw.simulate(paper, "fl-pd", Hover(), duration=0.5, save_every=50, actuators="rotors")
    with pytest.raises(quadlaw.ParameterError, match="logged rotor_speed"):
        SimResult.concat([shared, rot])
    with pytest.raises(quadlaw.ParameterError, match="results"):
        SimResult.concat([])
    with pytest.raises(quadlaw.ParameterError, match=r"results\[1\] must be a SimResult"):
        SimResult.concat([shared, "x"])


def test_select_rejects_bad_indices(shared):
    for bad, word in ((4, "idx must be a vehicle index"), ([0, 7], "idx must hold vehicle indices"),
                      (np.ones(3, bool), "bool mask must have shape"), ([0.5], "integer"), (True, "idx")):
        with pytest.raises(quadlaw.ParameterError, match=word):
            shared.select(bad)


def test_raise_if_diverged_names_vehicles_times_and_reasons(mixed, shared):
    shared.raise_if_diverged()
    with pytest.raises(DivergedError) as info:
        mixed.raise_if_diverged()
    msg = str(info.value)
    assert "1 of 3 vehicle(s)" in msg and "vehicle 1 (diverged, distance)" in msg
    assert f"t = {mixed.t_diverged[1]:.3f} s" in msg and "distance from the origin" in msg
    assert info.value.vehicles == [1] and info.value.reasons == [Reason.DISTANCE]
    assert isinstance(info.value, quadlaw.QuadlawError) and info.value.result is mixed
    with pytest.raises(quadlaw.ParameterError, match="max_listed must be an int >= 1"):
        mixed.raise_if_diverged(max_listed=0)


def _save_format_1(res: SimResult, path) -> None:
    """SimResult.save as of format 1 (before reason codes), copied verbatim."""
    arrays_names = (
        "t", "state", "wrench_cmd", "wrench_applied", "rotor_speed", "attitude_cmd",
        "limit_flags", "reference", "final_state", "t_diverged", "spawn_keys",
    )
    arrays = {k: getattr(res, k) for k in arrays_names if getattr(res, k) is not None}
    for k, v in res.metrics.items():
        arrays[f"metric_{k}"] = v
    meta = {
        "status": res.status.tolist(),
        "message": res.message,
        "config": res.config,
        "seed_entropy": str(res.seed_entropy),
        "format": "quadlaw.SimResult/1",
    }
    arrays["meta_json"] = np.frombuffer(json.dumps(meta, default=str).encode(), dtype=np.uint8)
    fd, tmp = tempfile.mkstemp(suffix=".tmp.npz", dir=os.path.dirname(path))
    os.close(fd)
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)


def test_format_1_files_still_load(mixed, tmp_path):
    path = tmp_path / "old.npz"
    _save_format_1(mixed, path)
    back = SimResult.load(path)
    _same(mixed, back)  # reasons read back from the messages
    assert list(back.reason) == [Reason.NONE, Reason.DISTANCE, Reason.NONE]


def test_format_2_keeps_reason_codes(mixed, tmp_path):
    path = mixed.save(tmp_path / "new")
    import zipfile

    with zipfile.ZipFile(path) as z:
        assert "reason.npy" in z.namelist()
    weird = mixed.select([0, 1])
    weird.reason = np.array([0, int(Reason.UNKNOWN)])  # a reason the message does not give
    _same(weird, SimResult.load(weird.save(tmp_path / "w")))
    with np.load(path) as z:
        arrays = dict(z)
    meta = json.loads(bytes(arrays["meta_json"]).decode())
    assert meta["format"] == "quadlaw.SimResult/2"
    meta["format"] = "quadlaw.SimResult/9"
    arrays["meta_json"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(tmp_path / "future.npz", **arrays)
    with pytest.raises(quadlaw.ParameterError, match="format must be one of quadlaw.SimResult/1, quadlaw.SimResult/2"):
        SimResult.load(tmp_path / "future.npz")
