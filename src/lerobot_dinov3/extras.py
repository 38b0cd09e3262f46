"""The package's optional parts: `pip install lerobot_policy_dinov3` is the policy alone, on LeRobot's own
dependencies (a real robot's LeRobotDataset needs nothing more); the extras add what the rest imports.

    [sim]    the robomimic and Push-T simulators and their envs, the scripted experts, the demo converters
    [study]  the study grid and its report ([sim] included: the grid evaluates in the simulators)
    [slurm]  `grid --launcher slurm|submitit-local`
    [all]    all of them (`make venv` installs it)

A command that needs a part that is not installed calls `require_extra` first, which ends it with one line
naming the `pip install` that fixes it, not with a traceback from deep inside an import.
"""

from __future__ import annotations

import importlib.util

DISTRIBUTION = "lerobot_policy_dinov3"

# What each extra installs, by the names it is imported under (pyproject.toml's optional-dependencies).
SIM_MODULES = ("robosuite", "mujoco", "gym_pusht", "pymunk", "h5py", "zarr", "scipy")
EXTRAS: dict[str, tuple[str, ...]] = {
    "sim": SIM_MODULES,
    "study": (*SIM_MODULES, "matplotlib"),
    "slurm": ("submitit",),
}


class MissingExtra(SystemExit):
    """A part of an extra is not installed. A SystemExit, so LeRobot's own scripts (lerobot-eval builds our
    envs) print it as one line and exit 1 instead of a traceback; `lerobot-dinov3` prints it as its errors."""


def require_extra(extra: str, purpose: str, modules: tuple[str, ...] | None = None) -> None:
    """Raise MissingExtra if `modules` (by default all the extra's) are not all installed; `purpose` says what
    needs them, e.g. "--env.type=robomimic" or "the scripted experts"."""
    missing = [name for name in modules or EXTRAS[extra] if importlib.util.find_spec(name) is None]
    if missing:
        raise MissingExtra(
            f"{', '.join(missing)} not installed, needed by {purpose}: pip install '{DISTRIBUTION}[{extra}]' "
            f"(from a checkout of the repository: pip install '.[{extra}]')"
        )
