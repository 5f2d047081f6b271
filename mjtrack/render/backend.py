"""Opening MuJoCo's offscreen renderer on the backend ``mjtrack.gl`` chose, with a one-line
error that names the fix when no backend works."""

import os

import mujoco

from mjtrack.errors import RenderBackendError
from mjtrack.gl import INSTALL_HINT

KNOWN_BACKENDS = ("egl", "osmesa", "glfw", "cgl", "wgl")
FLAGS_OFF = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
             mujoco.mjtRndFlag.mjRND_SKYBOX)


def open_renderer(model: mujoco.MjModel, width: int, height: int,
                  max_geom: int) -> mujoco.Renderer:
    """A ``mujoco.Renderer`` of ``width``×``height`` pixels with room for ``max_geom`` geoms.

    A request larger than the model's offscreen framebuffer enlarges the framebuffer rather
    than failing. Shadows, reflections and the skybox are off: a top-down software render
    spends most of its time on them and they show nothing here."""
    wanted = os.environ.get("MUJOCO_GL", "")
    loaded = mujoco_backend()
    if wanted and loaded and wanted != loaded:
        raise RenderBackendError(
            f"mujoco was imported with the {loaded} backend before MUJOCO_GL={wanted} was set: "
            "import mjtrack before mujoco, or set MUJOCO_GL in the environment")
    framebuffer = model.vis.global_
    framebuffer.offwidth = max(framebuffer.offwidth, width)
    framebuffer.offheight = max(framebuffer.offheight, height)
    try:
        renderer = mujoco.Renderer(model, height=height, width=width, max_geom=max_geom)
    except (ImportError, RuntimeError, AttributeError, OSError, mujoco.FatalError) as error:
        text = str(error).strip()
        reason = text.splitlines()[0] if text else type(error).__name__
        raise RenderBackendError(f"cannot render offscreen with MUJOCO_GL={wanted!r} "
                                 f"({reason}); {INSTALL_HINT}") from error
    for flag in FLAGS_OFF:
        renderer.scene.flags[flag] = 0
    return renderer


def mujoco_backend() -> str:
    """The backend mujoco bound when it was imported ('egl', 'osmesa', 'glfw'…), from the
    module of its GL context class; '' when it has none."""
    context = getattr(mujoco, "GLContext", None)
    module = getattr(context, "__module__", "") or ""
    name = module.rsplit(".", 1)[-1] if module.startswith("mujoco.") else ""
    return name if name in KNOWN_BACKENDS else ""


def scene_option() -> mujoco.MjvOption:
    """The arena (group 0) and the bodies' visual geoms (group 2): no collision geoms, no
    sites."""
    option = mujoco.MjvOption()
    option.geomgroup[:] = 0
    option.geomgroup[[0, 2]] = 1
    option.sitegroup[:] = 0
    return option
