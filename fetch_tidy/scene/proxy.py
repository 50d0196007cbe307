"""Procedural stand-ins for the ten YCB objects: primitives with their real size, mass and colours.

They need no files, so a fresh offline machine can build every scene. Each
stand-in fills the footprint and height given in :mod:`fetch_tidy.scene.catalog`.
"""

from __future__ import annotations

from fetch_tidy.scene.catalog import CATALOG, ObjectInfo
from fetch_tidy.scene.object_model import RGBA, ObjectModel, Part


def _rgba(rgb: tuple[float, float, float]) -> RGBA:
    return (rgb[0], rgb[1], rgb[2], 1.0)


def _parts(info: ObjectInfo) -> tuple[Part, ...]:
    hx, hy = info.half_extents
    h = info.height
    main, accent = (_rgba(c) for c in info.colors)
    if info.shape == "cylinder":
        band = 0.12 * h
        return (
            Part("cylinder", (hx, h / 2 - band), (0.0, 0.0, h / 2), rgba=main),
            Part("cylinder", (hx * 0.98, band / 2), (0.0, 0.0, band / 2), rgba=accent),
            Part("cylinder", (hx * 0.98, band / 2), (0.0, 0.0, h - band / 2), rgba=accent),
        )
    if info.shape == "box":
        stripe = min(0.25 * h, 0.02)
        return (
            Part("box", (hx, hy, (h - stripe) / 2), (0.0, 0.0, (h - stripe) / 2), rgba=main),
            Part("box", (hx, hy, stripe / 2), (0.0, 0.0, h - stripe / 2), rgba=accent),
        )
    if info.shape == "bottle":
        body_h = 0.78 * h
        cap_h = h - body_h
        return (
            Part("box", (hx, hy, body_h / 2), (0.0, 0.0, body_h / 2), rgba=main),
            Part("cylinder", (0.4 * hy, cap_h / 2), (0.25 * hx, 0.0, body_h + cap_h / 2), rgba=accent),
        )
    if info.shape == "drill":
        # Lying on its side: a body along x, a handle along y and a battery pack at the handle's end.
        t = h / 2
        return (
            Part("box", (hx, 0.32 * hy, t), (0.0, 0.55 * hy, t), rgba=main),
            Part("box", (0.22 * hx, 0.5 * hy, t), (0.25 * hx, -0.25 * hy, t), rgba=accent),
            Part("box", (0.45 * hx, 0.22 * hy, t), (0.25 * hx, -0.78 * hy, t), rgba=main),
        )
    raise AssertionError(f"no stand-in for shape {info.shape!r}")


def proxy_model(name: str) -> ObjectModel:
    """Build the stand-in of one object class (its parts both collide and are drawn)."""
    info = CATALOG[name]
    return ObjectModel(info=info, source="proxy", mass=info.mass, visual=(), collision=_parts(info), meshes={})
