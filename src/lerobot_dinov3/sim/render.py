"""The one render setting shared by evaluation and demo generation for the robosuite scenes.

robosuite's default offscreen rendering of two 84x84 cameras is slow on a CPU (Mesa llvmpipe), mostly
because the table/floor materials are reflective (an extra mirror pass) and because MSAA is on
(`offsamples=4`). Turning both off makes a step much faster (benchmarks/results/sim_step.txt), with images that
are almost identical at 84x84. Demos and evaluation must render the same way, so the demo generator calls `apply_render_setting`
too; never tweak rendering anywhere else.

The fast setting also culls, per camera and per render, the geoms whose bounding box lies outside the
camera's view frustum (the Panda's 168k-face meshes are most of the cost, and the wrist camera sees only
the fingers). Culling is exact: a geom outside the frustum contributes no pixel, and a test checks that
the images are identical with and without it. `benchmarks/sim_step.py` times the step with it on and off.

Both settings also make the sim's own GL context current before each render. robosuite does not, so with
several envs in one process (a sync vector env, the tests) every scene would be drawn with whichever
context was made current last, i.e. with another scene's uploaded meshes and textures.

All of this lives on the offscreen render context, which robosuite recreates only when the sim itself is
recreated (a hard reset or `reset_from_xml_string`). `ensure_render_setting` is cheap and idempotent:
call it after every reset and it re-applies the setting only when the context changed.
"""

from __future__ import annotations

import numpy as np  # mujoco is imported lazily: envs/configs.py (imported by every lerobot script) reads this file

RENDER_SETTINGS = ("fast", "default")


def choose_egl_device() -> None:
    """Call before robosuite creates a scene. robosuite picks its EGL device from CUDA_VISIBLE_DEVICES and
    fails (`int('')`) when that is set but empty, which is how job schedulers (SLURM, submitit) hide the GPUs
    from a CPU-only job. There the first EGL device is the right one (Mesa's, or the node's first GPU);
    an explicit MUJOCO_EGL_DEVICE_ID is left alone."""
    import os

    if os.environ.get("CUDA_VISIBLE_DEVICES") == "" and "MUJOCO_EGL_DEVICE_ID" not in os.environ:
        os.environ["MUJOCO_EGL_DEVICE_ID"] = "0"


def apply_render_setting(sim, setting: str = "fast") -> None:
    """Apply `setting` ("fast" or "default") to a robosuite MjSim's offscreen context.

    fast: MSAA off (offsamples=0, read only when the MjrContext is created, hence the rebuild) and the
    reflection pass off (a scene flag robosuite never resets), plus frustum culling. default: robosuite's
    own rendering. Either way each render runs on the sim's own GL context.
    """
    if setting not in RENDER_SETTINGS:
        raise ValueError(f"render setting must be one of {RENDER_SETTINGS}, got {setting!r}")
    ctx = getattr(sim, "_render_context_offscreen", None)
    if ctx is None:
        return
    if not isinstance(ctx.render, RenderOnOwnContext):
        ctx.render = RenderOnOwnContext(ctx)
    ctx.render.cull = setting == "fast"
    if setting == "fast":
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
    if ctx is None:
        return False
    if getattr(ctx, "_lerobot_dinov3_render_setting", None) == setting:
        return False
    apply_render_setting(sim, setting)
    return True


class RenderOnOwnContext:
    """Replaces a robosuite MjRenderContext's `render`: makes the context's GL context current and, when
    `cull` is set, hides the geoms a fixed camera cannot see for the duration of the draw.

    MuJoCo has no per-geom visibility switch in `mjv_updateScene` other than the geom group, so culled geoms
    are moved to a group the context does not draw for the duration of the call (geom groups play no part
    in physics). Geom positions are read from the same `mjData` fields `mjv_updateScene` draws from.
    """

    def __init__(self, ctx):
        self.ctx = ctx
        self.draw_scene = ctx.render  # the context's own bound method
        hidden = [g for g in range(len(ctx.vopt.geomgroup)) if not ctx.vopt.geomgroup[g]]
        self.hidden_group = hidden[-1] if hidden else None
        self.cull = True

    def __call__(self, width, height, camera_id=None, segmentation=False):
        # read_pixels, which robosuite calls right after, reads from this same (still current) context.
        self.ctx.gl_ctx.make_current()
        camera = camera_id
        if camera is None:  # robosuite then keeps the context's last camera
            import mujoco

            fixed = self.ctx.cam.type == mujoco.mjtCamera.mjCAMERA_FIXED
            camera = self.ctx.cam.fixedcamid if fixed else -1
        culled = self.culled_geoms(camera, width, height) if self.cull and camera >= 0 else None
        if culled is None or not culled.size:
            return self.draw_scene(width, height, camera_id=camera_id, segmentation=segmentation)
        model = self.ctx.model._model
        groups = model.geom_group[culled].copy()
        model.geom_group[culled] = self.hidden_group
        try:
            return self.draw_scene(width, height, camera_id=camera_id, segmentation=segmentation)
        finally:
            model.geom_group[culled] = groups

    def culled_geoms(self, camera: int, width: int, height: int) -> np.ndarray | None:
        """Indices of drawn geoms whose bounding box is entirely outside the camera's frustum."""
        import mujoco

        model, data = self.ctx.model._model, self.ctx.data._data
        if self.hidden_group is None or np.any(model.cam_sensorsize[camera]):
            return None  # physical-sensor intrinsics: a different frustum; draw everything
        flags = self.ctx.scn.flags
        if flags[mujoco.mjtRndFlag.mjRND_REFLECTION] or (
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] and np.any(model.light_castshadow)
        ):
            return None  # a geom out of view could still show in a reflection or cast a shadow into view
        drawn = np.asarray(self.ctx.vopt.geomgroup, dtype=bool)[model.geom_group]
        # Planes and other unbounded geoms have rbound 0: never cull those.
        candidates = np.flatnonzero(drawn & (model.geom_rbound > 0))
        # Each geom's oriented bounding box (geom_aabb: centre and half-sizes in the geom frame), expressed
        # in the camera frame, where the camera looks down -z with y up (cam_xmat's columns are its axes).
        cam_rot = data.cam_xmat[camera].reshape(3, 3)
        geom_rot = data.geom_xmat[candidates].reshape(-1, 3, 3)
        box = model.geom_aabb[candidates]
        world_centre = data.geom_xpos[candidates] + np.einsum("nij,nj->ni", geom_rot, box[:, :3])
        centre = (world_centre - data.cam_xpos[camera]) @ cam_rot
        axes = np.einsum("ji,njk->nik", cam_rot, geom_rot) * box[:, None, 3:]  # column k: half-axis k, camera frame
        margin = 1e-4
        tan_y = np.tan(np.deg2rad(model.cam_fovy[camera]) / 2)
        tan_x = tan_y * width / height
        extent = model.stat.extent
        # Outside the frustum = beyond one of its planes n.x > d (x in the camera frame, depth = -z):
        # far, near, and the four sides |x| > tan_x * depth, |y| > tan_y * depth.
        planes = [((0, 0, -1), model.vis.map.zfar * extent), ((0, 0, 1), -model.vis.map.znear * extent)]
        for sign in (1, -1):
            planes += [((sign, 0, tan_x), 0.0), ((0, sign, tan_y), 0.0)]
        outside = np.zeros(len(candidates), dtype=bool)
        for normal, offset in planes:
            normal = np.asarray(normal, dtype=np.float64)
            length = np.linalg.norm(normal)
            # A box is beyond a plane when its centre is, by more than the box's extent along the normal.
            reach = np.abs(np.einsum("nik,i->nk", axes, normal)).sum(axis=1) / length
            outside |= (centre @ normal - offset) / length > reach + margin
        return candidates[outside]
