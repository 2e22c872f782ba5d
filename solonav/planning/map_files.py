"""Occupancy maps in the ROS ``map_server`` format: an image plus a YAML file.

Loading follows ``map_server`` (ROS 1 ``map_server`` / ROS 2 ``nav2_map_server``): a pixel's shade is the mean of
its colour channels (and, in ``trinary`` mode only, of its alpha) scaled to [0, 1]; its occupancy is
``p = 1 - shade`` (``p = shade`` with ``negate``); ``trinary``: ``p > occupied_thresh`` is occupied,
``p < free_thresh`` free, anything else unknown; ``scale``: the same, except that a pixel that is not opaque is
unknown and the ones in between get ``rint(100 (p - free_thresh) / (occupied_thresh - free_thresh))``; ``raw``:
the cell is the pixel value ``rint(255 shade)`` if it is 0-100, else unknown (``negate`` is ignored).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from solonav.planning.maps import (
    FREE,
    MODES,
    OCCUPIED,
    SAVE_FREE_THRESH,
    SAVE_OCCUPIED_THRESH,
    UNKNOWN,
    MapError,
    OccupancyMap,
    check_mode,
    check_origin,
)
from solonav.utils.io import atomic_path, atomic_write_text
from solonav.utils.validation import ConfigError, check_finite


# --- map_server semantics --------------------------------------------------------------------------------------
def image_to_grid(pixels: np.ndarray, *, negate: bool = False, occupied_thresh: float = 0.65,
                  free_thresh: float = 0.196, mode: str = "trinary", max_value: int = 255) -> np.ndarray:
    """``map_server``'s conversion of image pixels (H, W) or (H, W, C) to an occupancy grid (row 0 at the bottom).

    Channels: 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA; ``max_value`` is the full-scale pixel value (255 for 8-bit,
    65535 for 16-bit images). See the module docstring for the rules.
    """
    _check_thresholds(occupied_thresh, free_thresh, "image_to_grid")
    mode = check_mode("mode", mode)
    px = np.asarray(pixels)
    if px.ndim == 2:
        px = px[..., None]
    if px.ndim != 3 or px.shape[2] not in (1, 2, 3, 4) or px.shape[0] < 1 or px.shape[1] < 1:
        raise MapError(f"map image must be (H, W) or (H, W, 1-4 channels), got shape {np.shape(pixels)}")
    px = px.astype(float) / float(max_value)
    has_alpha = px.shape[2] in (2, 4)
    colour = px[..., :-1] if has_alpha else px
    alpha = px[..., -1] if has_alpha else None
    if mode == "trinary" and has_alpha:
        shade = px.mean(axis=2)  # map_server averages alpha in with the colours in trinary mode
    else:
        shade = colour.mean(axis=2)
    if mode == "raw":
        value = np.rint(shade * 255.0)
        grid = np.where((value >= 0) & (value <= OCCUPIED), value, UNKNOWN)
    else:
        occ = shade if negate else 1.0 - shade
        grid = np.full(shade.shape, UNKNOWN, dtype=float)
        if mode == "scale":
            between = np.rint((occ - free_thresh) / max(occupied_thresh - free_thresh, 1e-12) * 100.0)
            grid = np.clip(between, 0, OCCUPIED)
        grid = np.where(occ > occupied_thresh, OCCUPIED, grid)
        grid = np.where(occ < free_thresh, FREE, grid)
        if mode == "scale" and alpha is not None:
            grid = np.where(alpha < 1.0, UNKNOWN, grid)
    return np.ascontiguousarray(grid.astype(np.int8)[::-1])


def _check_thresholds(occupied_thresh: Any, free_thresh: Any, where: str) -> tuple[float, float]:
    occ = _number(f"{where}: occupied_thresh", occupied_thresh)
    free = _number(f"{where}: free_thresh", free_thresh)
    for name, v in (("occupied_thresh", occ), ("free_thresh", free)):
        if not 0.0 <= v <= 1.0:
            raise MapError(f"{where}: {name} must be in [0, 1], got {v!r}")
    if free > occ:
        raise MapError(f"{where}: free_thresh ({free!r}) must not exceed occupied_thresh ({occ!r})")
    return occ, free


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise MapError(f"{name} must be a number, got {value!r}")
    try:
        return check_finite(name, value)
    except ConfigError as exc:
        raise MapError(str(exc)) from None


def _read_image(path: Path, where: str) -> tuple[np.ndarray, int]:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            img.load()
            m = img.mode
            if m == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif m == "1":
                img = img.convert("L")
            elif m == "PA":
                img = img.convert("RGBA")
            m = img.mode
            if m in ("L", "LA", "RGB", "RGBA"):
                return np.asarray(img), 255
            if m.startswith("I;16") or m == "I":
                return np.asarray(img).astype(np.int64), 65535
            raise MapError(f"{where}: image {str(path)!r} has unsupported pixel mode {m!r} (use 8/16-bit grey, "
                           f"grey+alpha, RGB or RGBA)")
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        if isinstance(exc, MapError):
            raise
        raise MapError(f"{where}: image {str(path)!r} could not be read as PGM/PNG: {exc}") from None


def load_map(yaml_path: str | os.PathLike) -> OccupancyMap:
    """Load a ``map_server`` map: the YAML (``image``, ``resolution``, ``origin``, ``negate``, ``occupied_thresh``,
    ``free_thresh``, optional ``mode``) and the image it names (relative to the YAML's folder).

    Raises :class:`MapError` naming the file, the field and the value for a missing file, malformed YAML, a
    missing or wrong field, or an unreadable image. Unknown fields are ignored, as ``map_server`` does.
    """
    import yaml

    path = Path(yaml_path)
    if not path.is_file():
        raise MapError(f"map YAML file {str(path)!r} does not exist")
    where = f"map YAML {str(path)!r}"
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise MapError(f"{where} is not valid YAML: {exc}") from None
    if not isinstance(doc, dict):
        raise MapError(f"{where} must be a mapping of fields (image, resolution, origin, ...), got {doc!r}")
    for key in ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"):
        if key not in doc:
            raise MapError(f"{where}: missing field {key!r}")
    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise MapError(f"{where}: image must be a file name, got {image!r}")
    resolution = _number(f"{where}: resolution", doc["resolution"])
    if resolution <= 0:
        raise MapError(f"{where}: resolution must be > 0, got {doc['resolution']!r}")
    origin = check_origin(f"{where}: origin", doc["origin"])
    negate = doc["negate"]
    if isinstance(negate, bool):
        negate = int(negate)
    if negate not in (0, 1) or isinstance(negate, float):
        raise MapError(f"{where}: negate must be 0 or 1, got {doc['negate']!r}")
    occ, free = _check_thresholds(doc["occupied_thresh"], doc["free_thresh"], where)
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise MapError(f"{where}: mode must be one of {list(MODES)}, got {mode!r}")
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    if not image_path.is_file():
        raise MapError(f"{where}: image file {str(image_path)!r} (field image: {image!r}) does not exist")
    pixels, max_value = _read_image(image_path, where)
    grid = image_to_grid(pixels, negate=bool(negate), occupied_thresh=occ, free_thresh=free, mode=mode,
                         max_value=max_value)
    return OccupancyMap(grid, resolution, origin)


def save_map(occupancy_map: OccupancyMap, yaml_path: str | os.PathLike, image: str | None = None,
             mode: str = "trinary") -> Path:
    """Write ``occupancy_map`` as ``map_saver`` does: the image (``<yaml stem>.pgm`` unless ``image`` names a
    ``.pgm``/``.png`` file beside the YAML), then the YAML; each atomically. Returns the YAML's path.

    ``trinary`` (default) loses the percentages of a ``scale`` map (see :meth:`OccupancyMap.to_image`); ``raw``
    keeps every value.
    """
    import yaml
    from PIL import Image

    if not isinstance(occupancy_map, OccupancyMap):
        raise ConfigError(f"save_map needs an OccupancyMap, got {type(occupancy_map).__name__}")
    mode = check_mode("save_map.mode", mode, ("trinary", "raw"))
    path = Path(yaml_path)
    image = image or path.with_suffix(".pgm").name
    if Path(image).name != image or Path(image).suffix.lower() not in (".pgm", ".png"):
        raise MapError(f"save_map.image must be a .pgm or .png file name beside the YAML, got {image!r}")
    fmt = "PPM" if image.lower().endswith(".pgm") else "PNG"
    pixels = occupancy_map.to_image(mode)
    with atomic_path(path.parent / image) as tmp:
        Image.fromarray(pixels, mode="L").save(tmp, format=fmt)
    doc = {
        "image": image,
        "mode": mode,
        "resolution": float(occupancy_map.resolution),
        "origin": [float(v) for v in occupancy_map.origin],
        "negate": 0,
        "occupied_thresh": SAVE_OCCUPIED_THRESH,
        "free_thresh": SAVE_FREE_THRESH,
    }
    atomic_write_text(path, yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    return path


__all__ = ["image_to_grid", "load_map", "save_map"]
