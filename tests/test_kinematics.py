"""Reading the state through :mod:`quadlaw.plant.kinematics`: the accessors compute what the
indexed code computed, bit for bit, and no controller, disturbance kind or monitor indexes
the state itself."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from quadlaw import _trig
from quadlaw.plant import conventions as C
from quadlaw.plant import kinematics as K
from quadlaw.plant.model import euler_rate_matrix, rotation
from quadlaw.sim.options import Measurement

SRC = Path(__file__).resolve().parent.parent / "src" / "quadlaw"


@pytest.fixture(scope="module")
def states() -> np.ndarray:
    rng = np.random.default_rng(7)
    return rng.uniform(-1.2, 1.2, (16, 12))


def test_accessors_read_the_conventions_slots(states):
    for s in states:
        assert K.position_W(s) == (s[0], s[1], s[2])
        assert K.velocity_W(s) == (s[6], s[7], s[8])
        assert K.euler(s) == (s[3], s[4], s[5])
        assert K.euler_rate(s) == (s[9], s[10], s[11])
        for i in range(C.STATE_SIZE):
            assert K.coordinate(s, i) == s[i]


def test_trig_rotation_and_body_rates_match_the_model(states):
    for s in states:
        phi, theta, psi = s[C.PHI], s[C.THETA], s[C.PSI]
        trig = K.euler_trig(s)
        (sf, cf), (st, ct), (sp, cp) = (_trig.sincos_call(a) for a in (phi, theta, psi))
        assert trig == (cf, sf, ct, st, cp, sp)  # the vector kernel's lanes' bits (quadlaw._trig)
        libm = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi))
        np.testing.assert_allclose(trig, libm, rtol=0, atol=2.3e-16)  # within 1 ulp of libm (|.| <= 1)
        R = np.empty((3, 3))
        K.R_WB_into(s, R)
        np.testing.assert_array_equal(R, rotation(phi, theta, psi))  # eq. (1), the same bits
        np.testing.assert_array_equal(np.array(K.R_WB_columns(trig)).T, R)  # columns b1 b2 b3
        w = np.array(K.w_B(s))
        np.testing.assert_allclose(w, euler_rate_matrix(phi, theta) @ s[C.EULER_RATE], rtol=0, atol=1e-14)
        assert K.w_B_trig(s, trig) == K.w_B(s)


def test_body_rates_are_the_angular_velocity_of_R_WB():
    """w_B = vee(R_WB^T dR_WB/dt): the body rates, not the Euler rates (eq. 3)."""
    s = np.array([0, 0, 0, 0.4, -0.7, 1.1, 0, 0, 0, 0.3, -0.2, 0.5])
    h = 1e-6
    R0, R1 = np.empty((3, 3)), np.empty((3, 3))
    K.R_WB_into(s, R0)
    s1 = s.copy()
    s1[C.EULER] += h * s[C.EULER_RATE]
    K.R_WB_into(s1, R1)
    W = R0.T @ (R1 - R0) / h  # skew(w_B) to O(h)
    np.testing.assert_allclose(K.w_B(s), (W[2, 1], W[0, 2], W[1, 0]), atol=1e-5)
    assert not np.allclose(K.w_B(s), s[C.EULER_RATE], atol=1e-2)


def test_noise_is_grouped_by_the_conventions_slices():
    std = Measurement(position_std=1.0, angle_std=2.0, velocity_std=3.0, rate_std=4.0).noise_std()
    assert std[C.POSITION].tolist() == [1.0] * 3
    assert std[C.EULER].tolist() == [2.0] * 3
    assert std[C.VELOCITY].tolist() == [3.0] * 3
    assert std[C.EULER_RATE].tolist() == [4.0] * 3


# --------------------------------------------------------------------------- no raw indices
STATE_NAMES = {"s", "state"}  # how controllers and disturbance kinds name the state
KERNEL_STATE_NAMES = {"s", "y", "yt", "sm", "state"}  # ... and the simulator's loop


def _has_number(node: ast.AST) -> bool:
    return any(isinstance(n, ast.Constant) and isinstance(n.value, int) for n in ast.walk(node))


def raw_state_reads(source: str, names: set[str], any_subscript: bool) -> list[str]:
    """Subscripts of a state variable: any (``any_subscript``), or one whose index holds an
    integer literal (``s[3]``, ``y[9:12]``, ``s[6 + j]``)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id in names:
            if any_subscript or _has_number(node.slice):
                found.append(f"line {node.lineno}: {ast.unparse(node)}")
    return found


def test_the_scanner_finds_raw_reads():
    bad = "def f(s, y):\n    a = s[3] + s[9:12] + s[6 + j]\n    b = y[2]\n    return s[j], state[..., 3]\n"
    assert len(raw_state_reads(bad, STATE_NAMES, any_subscript=True)) == 5
    assert len(raw_state_reads(bad, KERNEL_STATE_NAMES, any_subscript=False)) == 5  # y[2], not s[j]
    good = "def f(s, ws):\n    x, y, z = position_W(s)\n    return ws[3] + s.shape[0]\n"
    assert raw_state_reads(good, STATE_NAMES, any_subscript=True) == []


@pytest.mark.parametrize("package", ["control", "disturbances"])
def test_controllers_and_disturbances_read_the_state_through_kinematics(package):
    bad = {}
    for path in sorted((SRC / package).rglob("*.py")):
        hits = raw_state_reads(path.read_text(), STATE_NAMES, any_subscript=True)
        if hits:
            bad[str(path.relative_to(SRC))] = hits
    assert not bad, f"raw state indices (read through quadlaw.plant.kinematics instead): {bad}"


@pytest.mark.parametrize("module", ["sim/_kernel.py", "plant/so3.py"])
def test_the_simulators_monitors_and_the_euler_view_use_no_raw_index(module):
    hits = raw_state_reads((SRC / module).read_text(), KERNEL_STATE_NAMES, any_subscript=False)
    assert not hits, f"raw state indices in {module} (read through quadlaw.plant.kinematics instead): {hits}"


def test_the_compile_cache_follows_the_state_indices(tmp_path, monkeypatch):
    """Compiled code inlines the indices of conventions.py: editing them must change the cache."""
    from quadlaw import _jit

    root = tmp_path / "quadlaw"
    root.mkdir()
    (root / "conventions.py").write_text("X = 0\n")
    monkeypatch.setattr(_jit, "__file__", str(root / "_jit.py"))
    before = _jit._source_hash()
    (root / "conventions.py").write_text("X = 1\n")
    assert _jit._source_hash() != before


def test_the_compile_cache_follows_the_blend_intrinsic(tmp_path, monkeypatch):
    """Compiled code inlines quadlaw._blend's intrinsic (no ``njit`` in that file): editing it
    must change the cache."""
    from quadlaw import _jit

    root = tmp_path / "quadlaw"
    root.mkdir()
    (root / "_blend.py").write_text("A = 0\n")
    monkeypatch.setattr(_jit, "__file__", str(root / "_jit.py"))
    before = _jit._source_hash()
    (root / "_blend.py").write_text("A = 1\n")
    assert _jit._source_hash() != before
