"""How much geometry the image needs (no bpy): the tube profile's polygon sides.

A tube whose radius covers r pixels needs about one side per 1.5 pixels of its
circumference for its outline and shading not to show facets, and never fewer
than 6 or more than 24. A 2-pixel tube gets 9 sides, not 24: 15,000 streamlines
then cost a third of the vertices.
"""

import math


def pixel_footprint(camera, width: int) -> float:
    """World size of one pixel at the camera's look-at point (anywhere, orthographic)."""
    if getattr(camera, "orthographic", False):
        return camera.ortho_width / width
    d = math.dist(camera.position, camera.look_at)
    return 2.0 * d * math.tan(math.radians(camera.fov_horizontal_deg) / 2.0) / width


def tube_sides(camera, width: int, radius: float, lo: int = 6, hi: int = 24) -> int:
    """Polygon sides for tubes of `radius` (world units) in an image `width` pixels wide."""
    radius_px = radius / pixel_footprint(camera, width)
    return max(lo, min(hi, math.ceil(2.0 * math.pi * radius_px / 1.5)))
