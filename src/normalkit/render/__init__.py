"""The OpenGL renderer (the only package that imports moderngl, and only when a renderer is made).

    from normalkit.render import Renderer, RenderSettings, Light, Camera
    result = Renderer().render(scene, RenderSettings(size=(960, 540), shading="normal-mapped"))
"""

from .camera import Camera, frame_bounds, look_at, orbit, orthographic, perspective
from .renderer import AOVS, SHADINGS, Light, Renderer, RenderResult, RenderSettings, create_context
from .worker import RenderWorker

__all__ = ["AOVS", "SHADINGS", "Camera", "Light", "RenderResult", "RenderSettings", "RenderWorker", "Renderer",
           "create_context", "frame_bounds", "look_at", "orbit", "orthographic", "perspective"]
