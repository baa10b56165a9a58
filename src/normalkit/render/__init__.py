"""The OpenGL renderer (the only package that imports moderngl, and only when a renderer is made).

    from normalkit.render import Renderer, RenderSettings, Light, Camera
    result = Renderer().render(scene, RenderSettings(size=(960, 540), shading="pbr"))
"""

from .camera import Camera, frame_bounds, look_at, orbit, orthographic, perspective
from .renderer import (
                       AOVS,
                       NORMALS,
                       SHADINGS,
                       TONE_MAPPINGS,
                       Light,
                       Renderer,
                       RenderResult,
                       RenderSettings,
                       create_context,
                       default_lights,
)
from .worker import RenderWorker

__all__ = ["AOVS", "NORMALS", "SHADINGS", "TONE_MAPPINGS", "Camera", "Light", "RenderResult", "RenderSettings",
           "RenderWorker", "Renderer", "create_context", "default_lights", "frame_bounds", "look_at", "orbit",
           "orthographic", "perspective"]
