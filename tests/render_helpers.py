"""Helpers for the renderer tests: framing a test asset, and comparing paired cells of a normal AOV."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from normalkit.render import Camera, RenderSettings


def front_camera(scene, margin: float = 1.02) -> Camera:
    lo, hi = scene.bounds()
    c = (lo + hi) / 2
    half = max(hi[1] - lo[1], hi[0] - lo[0]) / 2 * margin  # square images: fit the larger extent
    return Camera(eye=(c[0], c[1], c[2] + 10.0), target=tuple(c), ortho=half)


def cell_pairs(mask: np.ndarray, *, min_pixels: int = 400):
    """Bounding boxes of (geometry, mapped) cell pairs.

    Each row of the test assets alternates a real-geometry cell and its normal-mapped twin. Cells that
    touch form one component, so components are split into squares (width / height of them), and the
    squares of a row pair up in order from the left.
    """
    labels, _ = ndimage.label(mask)
    squares = []
    for box in ndimage.find_objects(labels):
        if box is None:
            continue
        h, w = box[0].stop - box[0].start, box[1].stop - box[1].start
        k = int(round(w / h))
        if h * w < min_pixels or k < 1 or abs(w - k * h) > 0.06 * w:
            continue  # labels and bars: not a row of square cells
        for i in range(k):
            x0 = box[1].start + round(i * w / k)
            squares.append((box[0].start, slice(box[0].start, box[0].stop), slice(x0, x0 + h)))
    if squares:  # the cells all have one size; bars and labels do not
        size = np.median([q[1].stop - q[1].start for q in squares])
        squares = [q for q in squares if abs((q[1].stop - q[1].start) - size) <= 0.05 * size]
    squares.sort(key=lambda q: (q[0] // 8, q[2].start))
    pairs, i = [], 0
    while i + 1 < len(squares):
        (ya, ra, ca), (yb, rb, cb) = squares[i], squares[i + 1]
        if abs(ya - yb) <= 3:
            pairs.append(((ra, ca), (rb, cb)))
            i += 2
        else:
            i += 1
    return pairs


def pair_angles(normals: np.ndarray, mask: np.ndarray, pairs, *, inset: float = 0.12) -> np.ndarray:
    """Per pair: the angles (deg) between the two cells' normals at matching pixels, inset from the rims."""
    out = []
    for a, b in pairs:
        h = min(a[0].stop - a[0].start, b[0].stop - b[0].start)
        w = min(a[1].stop - a[1].start, b[1].stop - b[1].start)
        k, j = int(h * inset), int(w * inset)
        ga = normals[a[0].start + k:a[0].start + h - k, a[1].start + j:a[1].start + w - j, :3].astype(np.float64)
        gb = normals[b[0].start + k:b[0].start + h - k, b[1].start + j:b[1].start + w - j, :3].astype(np.float64)
        ma = mask[a[0].start + k:a[0].start + h - k, a[1].start + j:a[1].start + w - j]
        mb = mask[b[0].start + k:b[0].start + h - k, b[1].start + j:b[1].start + w - j]
        both = ma & mb
        cos = np.sum(ga * gb, -1) / np.linalg.norm(ga, axis=-1) / np.linalg.norm(gb, axis=-1)
        out.append(np.degrees(np.arccos(np.clip(cos[both], -1, 1))))
    return out


def settings(scene, **kw) -> RenderSettings:
    return RenderSettings(size=(1024, 1024), camera=front_camera(scene), aov="normal", **kw)
