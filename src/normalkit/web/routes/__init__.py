"""The studio's routes, one router per concern: ``pages`` (the page, its icon, the shaders), ``maps`` (the map,
height and colour previews, the download and its command line), ``files`` (state, uploads, check, convert,
the environment) and ``meshes`` (built-in and uploaded meshes for the 3D view)."""

from . import files, maps, meshes, pages

ROUTERS = (pages.router, files.router, maps.router, meshes.router)
