"""Simulation results: an object with a status per vehicle, not a tuple."""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..conventions import STATE_NAMES, WRENCH_NAMES
from ..errors import ParameterError

REASON_TEXT = {
    1: "the state is not finite",
    2: "the tilt acos(cos phi cos theta) exceeded {tilt:g} deg",
    3: "|cos phi| fell below {cos_phi:g} (Z-X-Y Euler singularity at phi = +-90 deg)",
    4: "the speed exceeded {speed:g} m/s",
    5: "the distance from the origin exceeded {distance:g} m",
}

METRIC_NAMES = (
    "rmse", "iae", "max_error", "final_error", "time_limited", "time_saturated",
    "chattering_T", "chattering_tau", "peak_thrust", "rms_thrust", "peak_torque", "rms_torque",
    "n_limited",
)


@dataclasses.dataclass
class SimResult:
    """Outcome of :func:`quadlaw.simulate` for a batch of N vehicles.

    Attributes (S = number of logged samples; arrays are NaN after a vehicle diverged):

    t : (S,) s; state : (N, S, 12); wrench_cmd, wrench_applied : (N, S, 4) [N, N m];
    rotor_speed : (N, S, 4) rad/s or None (ideal actuators); attitude_cmd : (N, S, 3)
    [phi_c, theta_c, psi_c] rad; limit_flags : (N, S) int (bits: 1 vertical, 2 tilt,
    4 thrust); reference : (S, 4, 5) or (N, S, 4, 5); final_state : (N, 12);
    status : (N,) "ok" or "diverged"; message : list of N strings; t_diverged : (N,) s (NaN if
    not); metrics : dict of (N,) arrays (see METRIC_NAMES); config : what was run; seeds :
    (N,) per-vehicle SeedSequence spawn keys (replay one vehicle alone with
    ``seed=result.seed_sequence(i)``).
    """

    t: np.ndarray
    state: np.ndarray | None
    wrench_cmd: np.ndarray | None
    wrench_applied: np.ndarray | None
    rotor_speed: np.ndarray | None
    attitude_cmd: np.ndarray | None
    limit_flags: np.ndarray | None
    reference: np.ndarray | None
    final_state: np.ndarray
    status: np.ndarray
    message: list[str]
    t_diverged: np.ndarray
    metrics: dict[str, np.ndarray]
    config: dict[str, Any]
    seed_entropy: int = 0
    spawn_keys: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 1), np.int64))

    # -- convenience ------------------------------------------------------------------------
    @property
    def n_vehicles(self) -> int:
        return int(self.final_state.shape[0])

    @property
    def success(self) -> np.ndarray:
        """(N,) bool: the vehicle did not diverge."""
        return self.status == "ok"

    @property
    def diverged(self) -> np.ndarray:
        return self.status == "diverged"

    def seed_sequence(self, i: int) -> np.random.SeedSequence:
        """The SeedSequence of vehicle i, to replay it alone (``simulate(..., seed=...)``)."""
        return np.random.SeedSequence(self.seed_entropy, spawn_key=tuple(int(k) for k in self.spawn_keys[i]))

    def reference_of(self, i: int) -> np.ndarray:
        """(S, 4, 5) reference of vehicle i."""
        if self.reference is None:
            raise ParameterError("this result has no logged reference (save_every=0)")
        return self.reference if self.reference.ndim == 3 else self.reference[i]

    def position_error(self, i: int = 0) -> np.ndarray:
        """(S, 3) position minus reference position of vehicle i, m."""
        if self.state is None:
            raise ParameterError("this result has no logged states (save_every=0)")
        return self.state[i, :, 0:3] - self.reference_of(i)[:, 0:3, 0]

    def summary(self) -> str:
        """A few lines: how many vehicles ran, diverged, and why."""
        n_div = int(self.diverged.sum())
        lines = [f"{self.n_vehicles} vehicle(s), {n_div} diverged"]
        for i in np.flatnonzero(self.diverged)[:10]:
            lines.append(f"  vehicle {i}: {self.message[i]}")
        return "\n".join(lines)

    # -- tables -------------------------------------------------------------------------------
    def to_pandas(self):
        """Long table: one row per (vehicle, logged time) with states, wrenches and reference."""
        import pandas as pd

        if self.state is None:
            raise ParameterError("this result has no time series (save_every=0); use metrics_frame()")
        N, S = self.state.shape[:2]
        cols: dict[str, np.ndarray] = {
            "vehicle": np.repeat(np.arange(N), S),
            "t": np.tile(self.t, N),
        }
        for c, name in enumerate(STATE_NAMES):
            cols[name] = self.state[:, :, c].ravel()
        for c, name in enumerate(WRENCH_NAMES):
            cols[f"{name}_cmd"] = self.wrench_cmd[:, :, c].ravel()
            cols[f"{name}_applied"] = self.wrench_applied[:, :, c].ravel()
        if self.rotor_speed is not None:
            for c in range(4):
                cols[f"omega{c + 1}"] = self.rotor_speed[:, :, c].ravel()
        for c, name in enumerate(("phi_c", "theta_c", "psi_c")):
            cols[name] = self.attitude_cmd[:, :, c].ravel()
        cols["limit_flags"] = self.limit_flags.ravel()
        ref = self.reference if self.reference.ndim == 4 else np.broadcast_to(self.reference, (N,) + self.reference.shape)
        for a, name in enumerate(("x", "y", "z", "psi")):
            cols[f"{name}_ref"] = ref[:, :, a, 0].ravel()
        return pd.DataFrame(cols)

    def metrics_frame(self):
        """One row per vehicle: status, message, divergence time and running metrics."""
        import pandas as pd

        df = pd.DataFrame({k: v for k, v in self.metrics.items()})
        df.insert(0, "vehicle", np.arange(self.n_vehicles))
        df.insert(1, "status", self.status)
        df.insert(2, "t_diverged", self.t_diverged)
        df["message"] = self.message
        return df

    # -- files --------------------------------------------------------------------------------
    _ARRAYS = (
        "t", "state", "wrench_cmd", "wrench_applied", "rotor_speed", "attitude_cmd",
        "limit_flags", "reference", "final_state", "t_diverged", "spawn_keys",
    )

    def save(self, path: str | os.PathLike) -> Path:
        """Write an ``.npz`` (NumPy's open zip-of-arrays format, metadata as JSON inside).

        The file is written to a temporary name and renamed, so an existing file is never
        half-overwritten.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        arrays = {k: getattr(self, k) for k in self._ARRAYS if getattr(self, k) is not None}
        for k, v in self.metrics.items():
            arrays[f"metric_{k}"] = v
        meta = {
            "status": self.status.tolist(),
            "message": self.message,
            "config": self.config,
            "seed_entropy": str(self.seed_entropy),
            "format": "quadlaw.SimResult/1",
        }
        arrays["meta_json"] = np.frombuffer(json.dumps(meta, default=str).encode(), dtype=np.uint8)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp.npz", dir=path.parent)
        os.close(fd)
        try:
            np.savez_compressed(tmp, **arrays)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> SimResult:
        """Read a file written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta_json"]).decode())
            get = {k: (z[k] if k in z.files else None) for k in cls._ARRAYS}
            metrics = {k[len("metric_"):]: z[k] for k in z.files if k.startswith("metric_")}
        return cls(
            t=get["t"], state=get["state"], wrench_cmd=get["wrench_cmd"],
            wrench_applied=get["wrench_applied"], rotor_speed=get["rotor_speed"],
            attitude_cmd=get["attitude_cmd"], limit_flags=get["limit_flags"],
            reference=get["reference"], final_state=get["final_state"],
            status=np.array(meta["status"]), message=list(meta["message"]),
            t_diverged=get["t_diverged"], metrics=metrics, config=meta["config"],
            seed_entropy=int(meta["seed_entropy"]),
            spawn_keys=get["spawn_keys"] if get["spawn_keys"] is not None else np.zeros((0, 1), np.int64),
        )
