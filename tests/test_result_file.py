"""SimResult.load on a file that is not a good result: one ResultFileError naming the file and
what is wrong, for every way a file can be bad; good files of format 1 and 2 still load."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

import quadlaw
from quadlaw import ResultFileError, SimResult


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """(path, arrays) of a good two-vehicle result with logs, and its arrays by name."""
    res = quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "circle", duration=0.02, n_vehicles=2,
                           actuators="rotors", save_every=5)
    path = res.save(tmp_path_factory.mktemp("good") / "good.npz")
    with np.load(path) as z:
        arrays = dict(z)
    return path, arrays


def _meta(arrays):
    return json.loads(bytes(arrays["meta_json"]).decode())


def _with_meta(arrays, **changes):
    meta = {**_meta(arrays), **changes}
    return {**arrays, "meta_json": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)}


def _edit(arrays, drop=(), **replace):
    out = {k: v for k, v in arrays.items() if k not in drop}
    out.update(replace)
    return out


def _write_npz(path, arrays):
    np.savez(path, **arrays)
    return path


BAD = [
    # (id, how to make the file from (tmp path, good path, good arrays), what the message says)
    ("empty", lambda p, g, a: p.write_bytes(b""), "the file is empty"),
    ("text file", lambda p, g, a: p.write_text("time,x\n0,1\n"), "not an .npz archive"),
    ("a .npy, not an .npz", lambda p, g, a: np.save(open(p, "wb"), np.zeros(3)), "not an .npz archive"),
    ("truncated to half", lambda p, g, a: p.write_bytes(g.read_bytes()[: len(g.read_bytes()) // 2]), "truncated or damaged"),
    ("truncated to 100 bytes", lambda p, g, a: p.write_bytes(g.read_bytes()[:100]), "truncated or damaged"),
    ("a zip that is not ours", lambda p, g, a: zipfile.ZipFile(p, "w").writestr("notes.txt", "hello"), "no meta_json"),
    ("a plain np.savez of other arrays", lambda p, g, a: _write_npz(p, {"x": np.arange(3), "y": np.ones(2)}), "no meta_json"),
    ("meta_json not JSON", lambda p, g, a: _write_npz(p, _edit(a, meta_json=np.frombuffer(b"{oops", np.uint8))), "not JSON"),
    ("meta_json a list", lambda p, g, a: _write_npz(p, _edit(a, meta_json=np.frombuffer(b"[1, 2]", np.uint8))),
     "must be a JSON object"),
    ("meta_json of floats", lambda p, g, a: _write_npz(p, _edit(a, meta_json=np.zeros(4))), "meta_json must be a 1-D uint8"),
    ("unknown format tag", lambda p, g, a: _write_npz(p, _with_meta(a, format="otherlib/1")),
     "format must be one of quadlaw.SimResult/1, quadlaw.SimResult/2, quadlaw.SimResult/3, quadlaw.SimResult/4, quadlaw.SimResult/5, got 'otherlib/1'"),
    ("newer format", lambda p, g, a: _write_npz(p, _with_meta(a, format="quadlaw.SimResult/6")),
     "written by a newer quadlaw"),
    ("no format tag", lambda p, g, a: _write_npz(p, _with_meta(a, format=None)), "format must be one of"),
    ("meta without status", lambda p, g, a: _write_npz(p, _edit(a, meta_json=np.frombuffer(
        json.dumps({k: v for k, v in _meta(a).items() if k != "status"}).encode(), np.uint8))), "lacks status"),
    ("status not strings", lambda p, g, a: _write_npz(p, _with_meta(a, status=[1, 2])), "status must be a list of strings"),
    ("unknown status", lambda p, g, a: _write_npz(p, _with_meta(a, status=["ok", "exploded"])), "exploded"),
    ("messages disagree with status", lambda p, g, a: _write_npz(p, _with_meta(a, message=["ok"])), "2 status entries but 1"),
    ("seed_entropy not a number", lambda p, g, a: _write_npz(p, _with_meta(a, seed_entropy="abc")), "seed_entropy"),
    ("missing t", lambda p, g, a: _write_npz(p, _edit(a, drop=("t",))), "missing array(s) t"),
    ("missing final_state", lambda p, g, a: _write_npz(p, _edit(a, drop=("final_state",))), "final_state"),
    ("format 2 without reason", lambda p, g, a: _write_npz(p, _edit(a, drop=("reason",))), "missing array reason"),
    ("state of the wrong length", lambda p, g, a: _write_npz(p, _edit(a, state=a["state"][:, :-1])), "state must have shape (2, 5, 12)"),
    ("state for 3 vehicles", lambda p, g, a: _write_npz(p, _edit(a, state=np.zeros((3, 5, 12)))), "state must have shape"),
    ("final_state (2, 11)", lambda p, g, a: _write_npz(p, _edit(a, final_state=np.zeros((2, 11)))), "final_state must have shape (2, 12)"),
    ("t 2-D", lambda p, g, a: _write_npz(p, _edit(a, t=np.zeros((5, 1)))), "t must have shape (T,)"),
    ("t_diverged for 1 vehicle", lambda p, g, a: _write_npz(p, _edit(a, t_diverged=np.zeros(1))), "t_diverged must have shape (2,)"),
    ("state as strings", lambda p, g, a: _write_npz(p, _edit(a, state=a["state"].astype(str))), "state must have dtype float"),
    ("reason as floats", lambda p, g, a: _write_npz(p, _edit(a, reason=np.zeros(2))), "reason must have dtype int"),
    ("limit_flags as floats", lambda p, g, a: _write_npz(p, _edit(a, limit_flags=a["limit_flags"].astype(float))),
     "limit_flags must have dtype int"),
    ("reference of the wrong shape", lambda p, g, a: _write_npz(p, _edit(a, reference=np.zeros((5, 4)))), "reference must have shape"),
    ("metric of the wrong length", lambda p, g, a: _write_npz(p, _edit(a, metric_rmse=np.zeros(3))), "metric_rmse must be a number per vehicle"),
    ("spawn_keys as floats", lambda p, g, a: _write_npz(p, _edit(a, spawn_keys=np.zeros((2, 1)))), "spawn_keys must be an int array"),
]


@pytest.mark.parametrize("id, make, says", BAD, ids=[b[0] for b in BAD])
def test_a_bad_file_gives_one_error_naming_the_file(saved, tmp_path, id, make, says):
    good, arrays = saved
    path = tmp_path / "bad.npz"
    make(path, good, arrays)
    with pytest.raises(ResultFileError) as info:
        SimResult.load(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    assert says in message and "\n" not in message, message
    assert isinstance(info.value, ValueError) and isinstance(info.value, quadlaw.ParameterError)


def test_a_missing_file_is_the_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        SimResult.load(tmp_path / "absent.npz")


def test_good_files_load_unchanged(saved, tmp_path):
    good, arrays = saved
    back = SimResult.load(good)
    assert back.state.shape == (2, 5, 12) and list(back.status) == ["ok", "ok"]
    no_logs = quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.01, save_every=0, plant="so3")
    again = SimResult.load(no_logs.save(tmp_path / "no_logs"))
    np.testing.assert_array_equal(again.final_state, no_logs.final_state)
    assert again.state is None and again.t.shape == (0,)


# -- format 3: compact ------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=["ideal", "rotors"])
def flown(request):
    return quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "circle", duration=0.5, n_vehicles=2,
                            actuators=request.param, save_every=2)


EXACT = {"state": (0, 1, 2, 8), "reference": (0, 5, 10, 11)}


def test_compact_files_keep_the_exact_columns_bit_for_bit_and_the_rest_to_float32(flown, tmp_path):
    full = flown.save(tmp_path / "full.npz")
    small = flown.save(tmp_path / "small.npz", float32=True, exact=EXACT)
    assert small.stat().st_size < 0.75 * full.stat().st_size
    back = SimResult.load(small)
    for name in ("t", "final_state", "t_diverged", "reason", "limit_flags"):
        assert np.array_equal(getattr(back, name), getattr(flown, name), equal_nan=name == "t_diverged"), name
    assert all(np.array_equal(back.metrics[k], v, equal_nan=True) for k, v in flown.metrics.items())
    assert back.status.tolist() == flown.status.tolist() and back.message == flown.message
    cols = list(EXACT["state"])
    assert back.state.dtype == np.float64 and np.array_equal(back.state[..., cols], flown.state[..., cols])
    assert all(getattr(back, k).flags.c_contiguous for k in ("state", "reference", "wrench_cmd", "wrench_applied"))
    ref, ref_back = flown.reference.reshape(*flown.reference.shape[:-2], 20), back.reference.reshape(*back.reference.shape[:-2], 20)
    assert np.array_equal(ref_back[..., list(EXACT["reference"])], ref[..., list(EXACT["reference"])])
    for name in ("state", "wrench_cmd", "wrench_applied", "rotor_speed", "attitude_cmd", "reference"):
        a, b = getattr(flown, name), getattr(back, name)
        if a is None:  # (rotor speeds under ideal actuators)
            assert b is None
            continue
        want = a.astype(np.float32).astype(np.float64)  # float32's rounding, no more
        flat = want.reshape(*want.shape[: want.ndim - (2 if name == "reference" else 1)], -1)
        cols = list(EXACT.get(name, ()))
        flat[..., cols] = a.reshape(flat.shape)[..., cols]
        assert np.array_equal(b, want), name
        assert np.all(np.abs(b - a) <= 2.0**-24 * np.abs(a)), name
    with np.load(small) as z:  # what np.load alone sees
        assert z["state"].dtype == np.float32 and z["exact_state"].dtype == np.float64
        assert z["state"].flags.f_contiguous and z["state"].shape == flown.state.shape  # stored by channel
        assert "t" not in z.files  # evenly spaced: start, step and n in meta_json
        assert ("wrench_applied" in z.files) == (flown.config.get("actuators") == "rotors")  # equal: stored once
        assert json.loads(bytes(z["meta_json"]).decode())["format"] == "quadlaw.SimResult/3"


def test_exact_alone_keeps_float64_and_bad_arguments_are_named(flown, tmp_path):
    back = SimResult.load(flown.save(tmp_path / "e.npz", exact={"state": (2,)}))
    assert np.array_equal(back.state, flown.state) and np.array_equal(back.wrench_applied, flown.wrench_applied)
    with pytest.raises(quadlaw.ParameterError, match=r"exact\['state'\] must be column indices in 0..11, got \(12,\)"):
        flown.save(tmp_path / "x.npz", float32=True, exact={"state": (12,)})
    back = SimResult.load(flown.save(tmp_path / "r.npz", float32=True, exact={"rotor_speed": (0, 3)}))
    if flown.rotor_speed is None:  # not logged: nothing to keep, no error
        assert back.rotor_speed is None
    else:
        assert np.array_equal(back.rotor_speed[..., [0, 3]], flown.rotor_speed[..., [0, 3]])
    with pytest.raises(quadlaw.ParameterError, match="exact keys must be time series"):
        flown.save(tmp_path / "x.npz", exact={"t": (0,)})
    with pytest.raises(quadlaw.ParameterError, match="float32 must be True or False"):
        flown.save(tmp_path / "x.npz", float32=1)


def test_a_compact_file_whose_exact_columns_do_not_fit_is_refused(flown, tmp_path):
    path = flown.save(tmp_path / "c.npz", float32=True, exact=EXACT)
    with np.load(path) as z:
        arrays = dict(z)
    bad = tmp_path / "bad.npz"
    np.savez(bad, **_edit(arrays, exact_state=arrays["exact_state"][..., :2]))
    with pytest.raises(ResultFileError, match="bad.npz: .*exact_state"):
        SimResult.load(bad)
    np.savez(bad, **_with_meta(arrays, exact={"state": [0, 1, 2, 99]}))
    with pytest.raises(ResultFileError, match="bad.npz: .*exact_state"):
        SimResult.load(bad)
    np.savez(bad, **_edit(arrays, drop=("exact_reference",)))
    with pytest.raises(ResultFileError, match="bad.npz: .*exact_reference"):
        SimResult.load(bad)


def test_exact_columns_beyond_float32_still_read_back_bit_for_bit(flown, tmp_path):
    import dataclasses

    state = flown.state.copy()
    state[0, 3, 0], state[0, 4, 1], state[1, 5, 2], state[1, 6, 2] = 1e300, np.inf, -np.inf, np.nan
    t = flown.t.copy()
    t[5] += 1e-7  # not evenly spaced: kept as an array
    odd = dataclasses.replace(flown, state=state, t=t)
    path = odd.save(tmp_path / "odd.npz", float32=True, exact=EXACT)
    with np.load(path) as z:
        meta = json.loads(bytes(z["meta_json"]).decode())
    assert meta["exact_residual"] == ["reference"]  # the state's differences would not add back
    back = SimResult.load(path)
    assert np.array_equal(back.state[..., [0, 1, 2, 8]], state[..., [0, 1, 2, 8]], equal_nan=True)
    assert np.array_equal(back.t, t) and meta["t_rule"] == {}
    plain = SimResult.load(flown.save(tmp_path / "plain.npz", float32=True, exact=EXACT))
    assert np.array_equal(plain.state[..., [0, 1, 2, 8]], flown.state[..., [0, 1, 2, 8]])


# -- format 4: packed ------------------------------------------------------------------------------
def _bits(a):
    return None if a is None else np.ascontiguousarray(a).view(np.uint64 if a.dtype.itemsize == 8 else np.uint32)


def test_packed_files_read_back_bit_for_bit_as_the_compact_ones_and_pack_smaller(flown, tmp_path):
    compact = flown.save(tmp_path / "c.npz", float32=True, exact=EXACT)
    packed = flown.save(tmp_path / "p.npz", float32=True, exact=EXACT, packed=True)
    a, b = SimResult.load(compact), SimResult.load(packed)
    for name in (*SimResult._ARRAYS, "status"):
        u, v = getattr(a, name), getattr(b, name)
        if u is None or v is None:
            assert u is v, name
        elif u.dtype.kind == "f":  # bit for bit, NaN payloads too
            assert u.shape == v.shape and v.flags.c_contiguous and np.array_equal(_bits(u), _bits(v)), name
        else:
            assert np.array_equal(u, v), name
    assert a.metrics.keys() == b.metrics.keys() and all(np.array_equal(a.metrics[k], b.metrics[k], equal_nan=True)
                                                        for k in a.metrics)
    assert packed.stat().st_size < 0.85 * compact.stat().st_size
    with np.load(packed) as z:  # what np.load alone sees: byte planes, float32 ones differenced
        meta = json.loads(bytes(z["meta_json"]).decode())
        assert meta["format"] == "quadlaw.SimResult/4"
        assert z["state"].dtype == np.uint8 and z["state"].shape == (4, flown.state.size)
        assert z["exact_state"].shape == (8, flown.state[..., :4].size)
        assert meta["packed"]["state"] == {"dtype": "float32", "shape": list(flown.state.shape), "time_axis": 1,
                                           "order": 3}
        assert meta["packed"]["exact_state"]["order"] == 5 and meta["exact_residual"] == []


def test_packing_is_exact_for_any_bits_and_the_plain_save_is_unchanged(flown, tmp_path):
    """NaN, inf, subnormals, sign flips and values beyond float32 between neighbouring samples:
    the wrapping integer differences give every bit back."""
    import dataclasses

    rng = np.random.default_rng(5)
    state = flown.state.copy()
    state[..., 3:6] = rng.standard_normal(state[..., 3:6].shape) * 10.0 ** rng.integers(-40, 40, state[..., 3:6].shape)
    state[0, 1, 4], state[0, 2, 4], state[1, 3, 5], state[1, 4, 6] = np.nan, np.inf, -np.inf, 1e-45
    state[1, :, 0] = rng.standard_normal(state.shape[1]) * 1e300  # an exact column beyond float32
    odd = dataclasses.replace(flown, state=state)
    a = SimResult.load(odd.save(tmp_path / "c.npz", float32=True, exact=EXACT))
    b = SimResult.load(odd.save(tmp_path / "p.npz", float32=True, exact=EXACT, packed=True))
    assert np.array_equal(_bits(a.state), _bits(b.state)) and np.array_equal(_bits(a.reference), _bits(b.reference))
    assert np.array_equal(_bits(b.state[..., [0, 1, 2, 8]]), _bits(state[..., [0, 1, 2, 8]]))
    full = SimResult.load(flown.save(tmp_path / "f.npz", packed=False))
    assert np.array_equal(full.state, flown.state)
    with pytest.raises(quadlaw.ParameterError, match="packed must be True or False"):
        flown.save(tmp_path / "x.npz", float32=True, packed="yes")
    with pytest.raises(quadlaw.ParameterError, match="packed=True needs float32=True or exact columns"):
        flown.save(tmp_path / "x.npz", packed=True)


def test_a_packed_file_whose_planes_or_entries_do_not_fit_is_refused(flown, tmp_path):
    path = flown.save(tmp_path / "p.npz", float32=True, exact=EXACT, packed=True)
    with np.load(path) as z:
        arrays = dict(z)
    meta = _meta(arrays)
    bad = tmp_path / "bad.npz"
    cases = [
        (_edit(arrays, state=arrays["state"][:, :-1]), r"packed state must be uint8 of shape \(4, \d+\), got uint8"),
        (_edit(arrays, drop=("exact_state",)), "packed exact_state must be uint8 .* got nothing"),
        (_with_meta(arrays, packed={**meta["packed"], "state": {**meta["packed"]["state"], "dtype": "int8"}}),
         r"meta_json packed\['state'\] must give dtype"),
        (_with_meta(arrays, packed={**meta["packed"], "state": {**meta["packed"]["state"], "time_axis": 7}}),
         r"meta_json packed\['state'\] must give"),
        (_with_meta(arrays, packed={**meta["packed"], "state": {**meta["packed"]["state"], "order": 9}}),
         r"meta_json packed\['state'\] must give .*order \(0..8\)"),
        (_with_meta(arrays, packed=[1]), "meta_json packed must be an object"),
    ]
    for edited, message in cases:
        np.savez(bad, **edited)
        with pytest.raises(ResultFileError, match="bad.npz: .*" + message):
            SimResult.load(bad)


def test_an_empty_or_one_sample_result_saves_compact_and_packed(tmp_path):
    """A Simulation's result before its first step (T = 0) and after one (T = 1): the compact and
    packed forms reshape and difference nothing and read back as they were."""
    sim = quadlaw.Simulation(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.05, save_every=1)
    for steps in (0, 1):
        if steps:
            sim.step(1)
        r = sim.result()
        assert r.state.shape[1] == steps
        for packed in (False, True):
            back = SimResult.load(r.save(tmp_path / f"{steps}{packed}.npz", float32=True, exact=EXACT, packed=packed))
            assert back.state.shape == r.state.shape and back.reference.shape == r.reference.shape
            assert np.array_equal(back.state[..., [0, 1, 2, 8]], r.state[..., [0, 1, 2, 8]])
            assert np.array_equal(back.t, r.t)
        two = SimResult.load(r.save(tmp_path / f"{steps}two.npz", float32=True, packed=True, decimate=COARSE))
        assert two.decimation is None and two.state.shape == r.state.shape  # nothing to thin: one rate


# -- format 5: two rates ----------------------------------------------------------------------------
COARSE = quadlaw.sim.Decimation(4, {"state": (6, 7, 9), "reference": (1, 2, 19), "wrench_cmd": (3,), "rotor_speed": (0, 2)})


def test_a_two_rate_file_keeps_its_coarse_samples_and_draws_straight_lines_between(flown, tmp_path):
    """Format 5: the coarse columns read back as format 4 gives them at every 4th sample and the
    last, on the straight line between those elsewhere; every other column as format 4; the
    periods per column in the file; saving what was read keeps the two rates."""
    one = SimResult.load(flown.save(tmp_path / "one.npz", float32=True, exact=EXACT, packed=True))
    path = flown.save(tmp_path / "two.npz", float32=True, exact=EXACT, packed=True, decimate=COARSE)
    two = SimResult.load(path)
    if flown.rotor_speed is not None:  # (ideal: a coarse wrench_cmd is no longer stored once with wrench_applied)
        assert path.stat().st_size < (tmp_path / "one.npz").stat().st_size
    cols = {k: c for k, c in COARSE.columns.items() if getattr(flown, k) is not None}
    assert two.decimation == quadlaw.sim.Decimation(4, cols) and one.decimation is None
    n_t = flown.t.size
    idx = np.r_[np.arange(0, n_t, 4), [n_t - 1] if (n_t - 1) % 4 else []].astype(int)
    for name in ("state", "reference", "wrench_cmd", "wrench_applied", "rotor_speed", "attitude_cmd"):
        a, b = getattr(one, name), getattr(two, name)
        if a is None:
            assert b is None
            continue
        k = a.ndim - (2 if name == "reference" else 1)
        a, b = a.reshape(*a.shape[:k], -1), b.reshape(*b.shape[:k], -1)
        for c in range(a.shape[-1]):
            if c not in cols.get(name, ()):
                assert np.array_equal(a[..., c], b[..., c]), (name, c)
                continue
            assert np.array_equal(a[..., idx, c], b[..., idx, c]), (name, c)
            for j in range(n_t):  # between two stored samples: on their line, by sample number
                lo = idx[idx <= j].max()
                hi = idx[idx >= j].min()
                w = 0.0 if hi == lo else (j - lo) / (hi - lo)
                line = a[..., lo, c] + w * (a[..., hi, c] - a[..., lo, c])
                assert np.allclose(b[..., j, c], line, rtol=1e-12, atol=1e-12), (name, c, j)
    meta = json.loads(np.load(path)["meta_json"].tobytes())
    dt = float(flown.t[1] - flown.t[0])
    assert meta["format"] == "quadlaw.SimResult/5" and meta["coarse_every"] == 4
    assert meta["sample_period"]["state"] == [round(dt * (4 if c in (6, 7, 9) else 1), 12) for c in range(12)]
    assert two.to_pandas().attrs["sample_period"]["xd"] == round(4 * dt, 12)
    assert two.metrics.keys() == flown.metrics.keys()  # the float64 ones from one table, the rest as before
    assert all(np.array_equal(two.metrics[k], v, equal_nan=True) and two.metrics[k].dtype == v.dtype
               for k, v in flown.metrics.items())
    with np.load(path) as z:
        assert "metrics_table" in z.files and not any(k.startswith("metric_")
                                                     and z[k].dtype == np.float64 for k in z.files)
    again = SimResult.load(two.save(tmp_path / "again.npz"))  # not saved as if every sample were measured
    assert again.decimation == two.decimation
    assert np.array_equal(again.state, two.state) and np.array_equal(again.reference, two.reference)


def test_two_rate_arguments_and_damaged_two_rate_files_are_named(flown, tmp_path):
    with pytest.raises(quadlaw.ParameterError, match="Decimation.every must be an int >= 2"):
        quadlaw.sim.Decimation(1, {"state": (6,)})
    with pytest.raises(quadlaw.ParameterError, match="Decimation.columns keys must be time series"):
        quadlaw.sim.Decimation(10, {"t": (0,)})
    with pytest.raises(quadlaw.ParameterError, match="decimate needs packed=True"):
        flown.save(tmp_path / "x.npz", float32=True, decimate=COARSE)
    with pytest.raises(quadlaw.ParameterError, match=r"decimate.columns\['state'\] and exact\['state'\] both name columns \[8\]"):
        flown.save(tmp_path / "x.npz", float32=True, exact=EXACT, packed=True,
                   decimate=quadlaw.sim.Decimation(4, {"state": (8,)}))
    with pytest.raises(quadlaw.ParameterError, match=r"decimate.columns\['state'\] must be column indices in 0..11"):
        flown.save(tmp_path / "x.npz", float32=True, packed=True, decimate=quadlaw.sim.Decimation(4, {"state": (12,)}))
    path = flown.save(tmp_path / "p.npz", float32=True, exact=EXACT, packed=True, decimate=COARSE)
    with np.load(path) as z:
        arrays = dict(z)
    meta = _meta(arrays)
    bad = tmp_path / "bad.npz"
    cases = [
        (_with_meta(arrays, coarse_every=1), "coarse_every an int >= 2"),
        (_with_meta(arrays, coarse={**meta["coarse"], "state": [6, 7, 9, 10]}), "coarse_state .* does not match state"),
        (_with_meta(arrays, coarse={**meta["coarse"], "body_rate": [0]}), "coarse names 'body_rate'"),
        (_with_meta(arrays, coarse_every=5), "coarse_state .* does not match state"),
        (_edit(arrays, metrics_table=arrays["metrics_table"][1:]), "metrics_table .* does not match meta_json metrics_table"),
        (_edit(arrays, metric_rmse=np.zeros(2)), "metrics_table and metric_<name> arrays both hold rmse"),
    ]
    for edited, message in cases:
        np.savez(bad, **edited)
        with pytest.raises(ResultFileError, match="bad.npz: .*" + message):
            SimResult.load(bad)


def test_concat_and_select_keep_the_two_rates(flown, tmp_path):
    two = SimResult.load(flown.save(tmp_path / "two.npz", float32=True, packed=True, decimate=COARSE))
    assert two.select(1).decimation == two.decimation
    assert SimResult.concat([two.select(0), two.select(1)]).decimation == two.decimation
    with pytest.raises(quadlaw.ParameterError, match=r"results\[1\] was read with other decimated columns"):
        SimResult.concat([two.select(0), flown.select(1)])
