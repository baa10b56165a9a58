"""Commands that draw or serve: render, demo, studio, compile."""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from ..errors import NormalkitError
from ..ops import OPERATIONS
from ..options import Options, option
from ._common import add_options, force_option, show


@dataclass(frozen=True)
class StudioOptions(Options):
    operation = "studio"
    host: str = option("127.0.0.1", "address to listen on (this machine only by default)")
    port: int = option(8765, "port (0: any free one)", lo=0, hi=65535)
    open: bool = option(False, "open the page in the default browser")


@dataclass(frozen=True)
class DemoOptions(Options):
    operation = "demo"
    size: int = option(512, "texture size", lo=64, hi=4096, unit="texels")


def cmd_render(args, out: IO[str], err: IO[str]) -> int:
    op = OPERATIONS["render"]
    result = op.run({"scene": args.scene, "normal_map": args.normal_map, "albedo": args.albedo}, args.output,
                    op.options.from_namespace(args), overwrite=args.force)
    return show(result, out, err)


def cmd_demo(args, out: IO[str], err: IO[str]) -> int:
    from ..demo import run_demo

    options = DemoOptions.from_namespace(args)
    folder = Path(args.output)
    if folder.exists() and not folder.is_dir():
        raise NormalkitError(f"-o {folder}: exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not args.force:
        raise NormalkitError(f"-o {folder}: folder is not empty; use --force to replace the demo's files in it")
    index = run_demo(folder, size=options.size, log=err)
    print(f"demo written: {index}", file=out)
    return 0


def cmd_studio(args, out: IO[str], err: IO[str]) -> int:
    from ..web.app import serve
    from ..web.session import Session

    o = StudioOptions.from_namespace(args)
    if not _is_loopback(o.host):
        print(f"warning: --host {o.host}: anyone who can reach this machine on that network can use the studio",
              file=err)
    # the command line's images and bake are read (and refused) before the server starts
    session = Session(args.images, bake=args.bake)

    def ready(port: int) -> None:
        shown = f"[{o.host}]" if ":" in o.host else o.host
        url = f"http://{shown}:{port}/"
        print(f"normalkit studio on {url} (Ctrl-C to stop)", file=out, flush=True)
        if o.open:
            import webbrowser

            webbrowser.open(url)

    try:
        serve(session, host=o.host, port=o.port, ready=ready)
    finally:
        session.close()
    return 0


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def cmd_compile(args, out: IO[str], err: IO[str]) -> int:
    """Kept for scripts that call it: the kernels are compiled when the package is built (native/)."""
    from .. import _native

    print(f"nothing to compile: normalkit's kernels were compiled when it was installed ({_native.__name__}, "
          f"{_native.threads()} threads)", file=out)
    return 0


RENDER_EXAMPLES = """examples:
  normalkit render rocks-sphere -o sphere.png --light dir:-0.6,0.7,0.6
  normalkit render DamagedHelmet.glb -o helmet.png --exposure 0.5
  normalkit render brick-wall -o wall.png --uv-scale 3
  normalkit render cube -o cube.png --normal-map n_dx.png --from directx
  normalkit render model.glb -o n.npy --aov normal --ortho 1.2"""


def add_parsers(sub) -> None:
    r = sub.add_parser("render", help="render a mesh file or a built-in scene with per-pixel normals",
                       epilog=RENDER_EXAMPLES)
    from ..catalog import BUILTIN_SCENES, MESH_SUFFIXES

    r.add_argument("scene", metavar="SCENE", help=f"a mesh file ({'/'.join(MESH_SUFFIXES)}), or a built-in scene: "
                   f"{', '.join(BUILTIN_SCENES)}")
    r.add_argument("-o", "--output", required=True, help=".png/.tga/.tif (colour) or .npy/.exr (an AOV, float)")
    r.add_argument("--normal-map", metavar="MAP", help="use this normal map on every material")
    r.add_argument("--albedo", metavar="TEX", help="use this base-colour texture on every material")
    add_options(r, OPERATIONS["render"].options)
    force_option(r, "replace an existing output file")
    r.set_defaults(func=cmd_render)

    st = sub.add_parser("studio", help="a normal-map workbench in the browser, with a live 3D preview",
                        epilog="example:\n  normalkit studio photo.jpg --open     # http://127.0.0.1:8765/")
    st.add_argument("images", nargs="*", metavar="IMAGE", help="images to start with (rocks and bricks are built in)")
    st.add_argument("--bake", metavar="REPORT.json", help="show a bake's maps (the report of normalkit bake --report): "
                    "each in the Baked tab, the low-poly with its normal map in the 3D view")
    add_options(st, StudioOptions)
    st.set_defaults(func=cmd_studio)

    d = sub.add_parser("demo", help="the lecture's figures, on built-in content",
                       epilog="example:\n  normalkit demo -o demo-out     # then open demo-out/index.html")
    d.add_argument("-o", "--output", default="demo-out", help="folder (made if missing)")
    add_options(d, DemoOptions)
    force_option(d, "write into a folder that is not empty")
    d.set_defaults(func=cmd_demo)

    c = sub.add_parser("compile", help="nothing to do: the kernels are compiled when normalkit is installed (kept "
                       "for scripts that call it)")
    c.set_defaults(func=cmd_compile)
