"""Names the command line needs when it starts, declared where importing costs nothing (no NumPy): the scenes
``render`` draws by name and the mesh files normalkit reads."""

#: the scenes ``render`` draws by name (normalkit.scenes builds them)
BUILTIN_SCENES = ("rocks-sphere", "brick-wall", "brick-wall-geometry", "cube")
#: the mesh files normalkit reads (normalkit.io.meshes.LOADERS reads them)
MESH_SUFFIXES = (".gltf", ".glb", ".fbx", ".usd", ".usda", ".usdc", ".usdz", ".obj", ".ply")
#: the tangent-frame rules (normalkit.frame applies them)
FRAMES = ("mikktspace", "orthonormal")
