"""Demo section: flat, Gouraud and per-pixel rasterization against the exact sphere."""

import os

from ..images import save_figure
from ..raster.compare import compare, comparison_figure
from ..scene import default_scene_path
from ..scene_file import load_scene

DEMO_TESSELLATIONS = (12, 48)   #: rows of the demo figure: UV-sphere segments


def demo_raster(outdir):
    """Demo section: ``raster_compare.png``, the comparison figure of the default scene at
    :data:`DEMO_TESSELLATIONS`; returns ``[(path, description)]`` (README rows)."""
    scene = load_scene(default_scene_path())
    result = compare(scene, DEMO_TESSELLATIONS)
    path = os.path.join(os.fspath(outdir), "raster_compare.png")
    save_figure(comparison_figure(result, scene), path)
    numbers = "; ".join(
        f"{row['tessellation']} segments: " + ", ".join(
            f"{s} ΔE {r['stats']['delta_e_mean']:.2f} "
            f"(peak {100 * r['stats']['peak_error']:+.0f} %)"
            for s, r in row["results"].items()) for row in result["rows"])
    return [(path, f"the scanline rasterizer on the default scene's sphere tessellated with "
                   f"{' and '.join(map(str, DEMO_TESSELLATIONS))} UV-sphere segments: flat, "
                   f"Gouraud and per-pixel shading against the exact ray-cast sphere, with "
                   f"ΔE2000 and relative radiance error maps (`brdfviz raster --compare-out`); "
                   f"mean ΔE2000 and peak-highlight error: {numbers}")]
