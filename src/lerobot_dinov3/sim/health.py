"""Whether a sim step can be trusted.

MuJoCo warnings that mean the integration blew up. With auto-reset enabled (the default) MuJoCo then
silently resets mjData to the model defaults, so these counters (and a jump back in sim time) are the
only trace of it.
"""

from __future__ import annotations

import numpy as np

INSTABILITY_WARNINGS = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")


class SimHealth:
    """`reset(sim)` after an episode starts; `check(sim)` after each step says why it is not trustworthy."""

    def __init__(self):
        self._counts: dict[str, int] = {}
        self._last_time = 0.0

    @staticmethod
    def _warning_count(data, name: str) -> int:
        import mujoco

        return int(data.warning[int(getattr(mujoco.mjtWarning, name))].number)

    def reset(self, sim) -> None:
        data = sim.data._data
        self._counts = {name: self._warning_count(data, name) for name in INSTABILITY_WARNINGS}
        self._last_time = float(data.time)

    def check(self, sim) -> str | None:
        data = sim.data._data
        for name in INSTABILITY_WARNINGS:
            if self._warning_count(data, name) > self._counts.get(name, 0):
                return f"MuJoCo {name} (simulation unstable; MuJoCo auto-reset the state)"
        if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
            return "NaN/inf in qpos/qvel"
        if float(data.time) < self._last_time:
            return "sim time went backwards (MuJoCo auto-reset after an instability)"
        self._last_time = float(data.time)
        return None
