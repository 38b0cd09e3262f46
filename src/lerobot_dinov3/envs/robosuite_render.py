"""The one render setting shared by evaluation and demo generation for the robosuite scenes.

robosuite's default offscreen rendering costs 110-220 ms per step for two 84x84 cameras on a CPU (Mesa
llvmpipe), mostly because the table/floor materials are reflective (an extra mirror pass) and because
MSAA is on (`offsamples=4`). Turning both off gives ~30-65 ms with images that are almost identical at
84x84. Demos and evaluation must render the same way, so the demo generator calls `apply_render_setting`
too; never tweak rendering anywhere else.

Both knobs live on the offscreen render context, which robosuite recreates only when the sim itself is
recreated (a hard reset or `reset_from_xml_string`). `ensure_render_setting` is cheap and idempotent:
call it after every reset and it re-applies the setting only when the context changed.
"""

from __future__ import annotations

RENDER_SETTINGS = ("fast", "default")


def apply_render_setting(sim, setting: str = "fast") -> None:
    """Apply `setting` ("fast" or "default") to a robosuite MjSim's offscreen context.

    fast: MSAA off (offsamples=0, read only when the MjrContext is created, hence the rebuild) and the
    reflection pass off (a scene flag robosuite never resets). default: leave robosuite as it is.
    """
    if setting not in RENDER_SETTINGS:
        raise ValueError(f"render setting must be one of {RENDER_SETTINGS}, got {setting!r}")
    ctx = getattr(sim, "_render_context_offscreen", None)
    if ctx is None or setting == "default":
        return
    import mujoco

    sim.model._model.vis.quality.offsamples = 0
    ctx.gl_ctx.make_current()
    ctx.con.free()
    del ctx.con
    ctx._set_mujoco_context_and_buffers()
    ctx.scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    # Remember which context carries the setting, so ensure_render_setting can tell a rebuilt one.
    ctx._lerobot_dinov3_render_setting = setting


def ensure_render_setting(sim, setting: str = "fast") -> bool:
    """Re-apply the setting if the sim's render context is new (e.g. after an XML reset). Returns True if
    it had to (re-)apply it."""
    ctx = getattr(sim, "_render_context_offscreen", None)
    if ctx is None or setting == "default":
        return False
    if getattr(ctx, "_lerobot_dinov3_render_setting", None) == setting:
        return False
    apply_render_setting(sim, setting)
    return True
