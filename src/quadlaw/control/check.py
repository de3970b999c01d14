"""A public checker for controllers (in the spirit of Gymnasium's ``check_env``).

``check_controller`` runs a controller through the properties every controller must have and
raises ``ControllerCheckError`` naming the first that fails. The test-suite runs it over every
registered controller; run it over your own.
"""

from __future__ import annotations

import numpy as np

from ..errors import QuadlawError
from ..params import QuadParams, preset
from .controllers import CompiledController, Controller, PythonController
from .evaluate import controller_output


class ControllerCheckError(QuadlawError, AssertionError):
    """A controller violates one of the checked properties."""


def _output(controller: Controller, params: QuadParams, state: np.ndarray, reference: np.ndarray) -> np.ndarray:
    if isinstance(controller, CompiledController):
        return controller_output(controller, params, state, reference)[0]
    if isinstance(controller, PythonController):
        controller.reset(state.shape[0], params)
        return np.asarray(controller.compute(0.0, state, reference), dtype=float)
    raise ControllerCheckError(f"{type(controller).__name__} is neither a CompiledController nor a PythonController")


def check_controller(
    controller: Controller, params: QuadParams | None = None, *, fly: bool = True, seed: int = 0
) -> None:
    """Check a controller on ``params`` (default: the paper preset).

    1. at zero tracking error (hovering on a hover reference, any yaw) it commands hover,
       ``[m g, 0, 0, 0]``, to 1e-9 relative;
    2. its output for a batch of states has shape (N, 4), is finite, and is deterministic
       (the same inputs give the same bits);
    3. with ``fly=True``: a 3 s flight on a 0.5 m step stays bounded and ends within 5 cm.
    """
    from .. import references as refs
    from ..sim import simulate

    params = preset("paper") if params is None else params
    name = getattr(controller, "name", type(controller).__name__)
    rng = np.random.default_rng(seed)
    hover = np.array([params.hover_thrust, 0.0, 0.0, 0.0])
    for yaw in (0.0, 0.7, -2.5):
        pos = rng.normal(size=3)
        state = np.zeros((1, 12))
        state[0, 0:3], state[0, 5] = pos, yaw
        reference = refs.Hover(position=tuple(pos), yaw=yaw).evaluate(0.0)[None]
        u = _output(controller, params, state, reference)
        if u.shape != (1, 4):
            raise ControllerCheckError(f"{name}: output must have shape (1, 4), got {u.shape}")
        if not np.allclose(u[0], hover, rtol=1e-9, atol=1e-9 * params.hover_thrust):
            raise ControllerCheckError(f"{name}: at zero tracking error (yaw {yaw}) it commands {u[0]}, not hover {hover}")
    n = 16
    states = np.zeros((n, 12))
    states[:, 0:3] = rng.normal(scale=0.5, size=(n, 3))
    states[:, 3:6] = rng.uniform(-0.4, 0.4, size=(n, 3))
    states[:, 6:12] = rng.normal(scale=0.3, size=(n, 6))
    reference = np.broadcast_to(refs.Step(end=(1.0, -0.5, 0.3)).evaluate(1.0), (n, 4, 5)).copy()
    u1 = _output(controller, params, states, reference)
    u2 = _output(controller, params, states.copy(), reference.copy())
    if u1.shape != (n, 4):
        raise ControllerCheckError(f"{name}: output must have shape ({n}, 4), got {u1.shape}")
    if not np.all(np.isfinite(u1)):
        raise ControllerCheckError(f"{name}: output is not finite for ordinary states")
    if not np.array_equal(u1, u2):
        raise ControllerCheckError(f"{name}: output is not deterministic")
    if fly:
        res = simulate(params, controller, refs.Step(end=(0.5, 0.0, 0.0)), duration=3.0, save_every=0)
        if not res.success[0]:
            raise ControllerCheckError(f"{name}: a 0.5 m step {res.message[0]}")
        err = float(np.linalg.norm(res.final_state[0, 0:3] - [0.5, 0.0, 0.0]))
        if err > 0.05:
            raise ControllerCheckError(f"{name}: a 0.5 m step ends {err:.3f} m from the target after 3 s")
