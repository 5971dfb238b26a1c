"""The 13 shape descriptors of a binary silhouette (docs/reference.md section 4), and mask loading.

Owns turning a mask or a mask image into the ``vocabulary.DESCRIPTORS`` dict. Everything
is measured on the largest external contour of the mask; lengths are in pixels [px],
areas in [px^2]; all descriptors but ``convexity_defects`` (a count) are dimensionless.
OpenCV and numpy only.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from ..core.errors import FeatureError
from ..core.names import DESCRIPTORS

DEFECT_DEPTH_PX = 8.0
"""A convexity defect counts when it is deeper than this [px]."""

_MOMENTS = tuple(name for name in DESCRIPTORS if name.startswith("nu"))  # cv2.moments keys


def _largest_contour(mask: np.ndarray) -> np.ndarray:
    """The largest external contour of ``mask`` (nonzero = foreground), shape (N, 1, 2)."""
    mask = np.asarray(mask)
    if mask.ndim != 2 or mask.size == 0:
        raise FeatureError(f"a silhouette must be a non-empty 2-D array, got shape {mask.shape}")
    binary = (mask != 0).astype(np.uint8)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise FeatureError("empty silhouette: the mask has no foreground pixel")
    contour = max(contours, key=cv2.contourArea)
    area = cv2.contourArea(contour)
    if area <= 0 or len(contour) < 5:
        raise FeatureError(
            f"degenerate silhouette: largest contour has {len(contour)} points and area "
            f"{area:g} px^2 (needs >= 5 points and area > 0)"
        )
    return contour


def _defect_depths(contour: np.ndarray) -> np.ndarray:
    """Depth [px] of every convexity defect of ``contour``, deepest point to hull edge.

    OpenCV refuses contours whose hull indices are not monotonous (self-touching
    contours, common with 1-px-wide parts); those fall back to the same computation in
    numpy with the hull indices sorted along the contour.
    """
    hull = cv2.convexHull(contour, returnPoints=False)
    if hull is None or len(hull) <= 3:
        return np.zeros(0)
    try:
        defects = cv2.convexityDefects(contour, hull)
    except cv2.error:
        return _defect_depths_numpy(contour.reshape(-1, 2), np.unique(hull.ravel()))
    if defects is None:
        return np.zeros(0)
    return defects.reshape(-1, 4)[:, 3] / 256.0  # OpenCV 5: (N, 4), fixed-point depth


def _defect_depths_numpy(points: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """Defect depths [px] between consecutive (sorted) hull indices ``hull`` of ``points``."""
    pts = points.astype(np.float64)
    depths = []
    for start, end in zip(hull, np.roll(hull, -1), strict=True):
        between = np.arange(start + 1, end if end > start else end + len(pts)) % len(pts)
        edge = pts[end] - pts[start]
        norm = math.hypot(*edge)
        if between.size == 0 or norm == 0:
            continue
        rel = pts[between] - pts[start]
        depth = np.abs(edge[0] * rel[:, 1] - edge[1] * rel[:, 0]).max() / norm
        if depth > 0:
            depths.append(depth)
    return np.asarray(depths)


def describe(mask: np.ndarray) -> dict[str, float]:
    """The 13 descriptors of the largest external contour of ``mask``, in DESCRIPTORS order.

    ``mask`` is a 2-D array of any numeric or bool dtype, nonzero = foreground. Raises
    FeatureError when it is not 2-D, empty, or its largest contour is degenerate.
    """
    contour = _largest_contour(mask)
    area = cv2.contourArea(contour)  # [px^2]
    perimeter = cv2.arcLength(contour, True)  # [px]
    hull_perimeter = cv2.arcLength(cv2.convexHull(contour), True)  # [px]
    axes = cv2.fitEllipse(contour)[1]  # full axis lengths [px]
    _, radius = cv2.minEnclosingCircle(contour)  # [px]
    rect_w, rect_h = cv2.minAreaRect(contour)[1]  # [px]
    if max(axes) <= 0 or radius <= 0 or rect_w * rect_h <= 0:
        raise FeatureError("degenerate silhouette: zero-size ellipse, circle or rectangle")
    moments = cv2.moments(contour)
    values = {
        "convexity": (hull_perimeter / perimeter) ** 2,
        "eccentricity": min(axes) / max(axes),
        "compactness": min(1.0, 4.0 * math.pi * area / perimeter**2),
        "circularity": area / (math.pi * radius**2),
        "squareness": area / (rect_w * rect_h),
        "convexity_defects": float(np.count_nonzero(_defect_depths(contour) > DEFECT_DEPTH_PX)),
        **{name: moments[name] for name in _MOMENTS},
    }
    return {name: float(values[name]) for name in DESCRIPTORS}


def touches_border(mask: np.ndarray, margin: int = 1) -> bool:
    """True when a foreground pixel lies in the outer ``margin`` [px] rows or columns."""
    mask = np.asarray(mask)
    if mask.ndim != 2:
        raise FeatureError(f"a silhouette must be a 2-D array, got shape {mask.shape}")
    if margin < 0:
        raise FeatureError(f"border margin must be >= 0 px, got {margin}")
    if margin == 0:
        return False
    m = margin
    edges = (mask[:m], mask[-m:], mask[:, :m], mask[:, -m:])
    return any(np.count_nonzero(edge) for edge in edges)


#: The widest median filter [px]: a third of the iCub camera image's 240 px height. A wider
#: kernel erases every shape the camera frames, and its time grows with its size (a
#: 100,001 px kernel takes minutes an image).
MAX_SMOOTH = 81


def load_mask(path: str | Path, threshold: int = 20, smooth: int = 5) -> np.ndarray:
    """A bool mask from a PNG/JPEG: grey level > ``threshold``, then a median filter.

    The median filter (kernel ``smooth`` [px]) removes the compression and segmentation
    noise along edges that would inflate the perimeter. ``cv2.medianBlur`` needs an odd
    kernel, so an even ``smooth`` uses ``smooth + 1``; 0 or 1 disables the filter.
    Raises FeatureError for an unreadable file or out-of-range parameters.
    """
    if not 0 <= threshold <= 254:
        raise FeatureError(f"threshold must be in 0..254, got {threshold}")
    if not 0 <= smooth <= MAX_SMOOTH:
        raise FeatureError(f"smooth must be within 0..{MAX_SMOOTH} px, got {smooth}")
    if Path(path).is_dir():
        raise FeatureError(f"cannot read image {path}: is a directory")
    if not Path(path).is_file():
        raise FeatureError(f"cannot read image {path}: no such file")
    grey = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if grey is None:
        raise FeatureError(f"cannot read image {path}: not an image OpenCV can decode")
    binary = np.where(grey > threshold, 255, 0).astype(np.uint8)
    if smooth > 1:
        binary = cv2.medianBlur(binary, smooth | 1)
    return binary > 0


def describe_image(path: str | Path, threshold: int = 20, smooth: int = 5) -> dict[str, float]:
    """``describe(load_mask(path, threshold, smooth))``.

    A foreground that reaches all four borders is refused (FeatureError): its largest
    contour would be the image frame, not a shape (an all-white or inverted image).
    """
    mask = load_mask(path, threshold, smooth)
    if mask.size and all(np.count_nonzero(edge) for edge in (mask[0], mask[-1], mask[:, 0], mask[:, -1])):
        share = 100.0 * np.count_nonzero(mask) / mask.size
        raise FeatureError(f"{path}: the foreground ({share:.0f}% of the pixels) reaches all four "
                           "borders, so its outline is the image frame, not a shape (an inverted or "
                           "unsegmented image? foreground must be brighter than --threshold)")
    try:
        return describe(mask)
    except FeatureError:
        why = _vanished_under(path, threshold, smooth) if smooth > 1 else None
        if why is None:
            raise
        raise FeatureError(why) from None


def _vanished_under(path: str | Path, threshold: int, smooth: int) -> str | None:
    """Why a shape has no descriptors when the median filter alone erased it (parts
    thinner than about half the kernel go), with the largest of a few smaller kernels
    that keeps it: None when it has none without the filter either."""

    def kept(kernel: int) -> bool:
        try:
            describe(load_mask(path, threshold, kernel))
        except FeatureError:
            return False
        return True

    if not kept(0):
        return None
    kernel = smooth | 1  # load_mask's odd kernel
    smaller = next((k for k in range(kernel - 2, 2, -2)[:8] if kept(k)), 0)
    what = f"a smaller --smooth, such as {smaller}, or 0 (off)" if smaller else "--smooth 0 (off)"
    return (f"{path}: the shape vanished under --smooth {smooth} (the median filter erases "
            f"parts thinner than about {kernel // 2 + 1} px): give {what}")
