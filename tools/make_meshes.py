"""Generate the meshes of the part library (``parts/meshes/``), deterministically.

Run from anywhere: ``python tools/make_meshes.py``. Meshes are written in mm
(the part files say ``units: mm``), so a regenerated file is byte-identical to
the committed one. The shapes are :mod:`mesh_shapes`'s: the paper's block
(centred on its CoM), the H and T of the assembly demo (centred on their
bounding boxes, as the generated ``shape: {h: …}`` and ``{t: …}`` are), a
hexagonal nut (24 mm across flats, 13 mm thick, a 14 mm bore) and a wedge
(a 60 × 30 mm ramp from 30 mm to 8 mm high).
"""

from __future__ import annotations

import sys
from pathlib import Path

import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mesh_shapes  # noqa: E402

MESHES = Path(__file__).resolve().parents[1] / "parts" / "meshes"


def block() -> trimesh.Trimesh:
    """The paper's wooden block: 60 × 30 × 30 mm along the part's x, y, z, centred on its CoM."""
    return trimesh.creation.box(extents=(60.0, 30.0, 30.0))


GENERATORS = {
    "block.obj": block,
    "h_part.obj": lambda: mesh_shapes.letter_h(width=50, height=50, thickness=20, leg=12, bar=12),
    "t_part.obj": lambda: mesh_shapes.letter_t(width=50, height=29, thickness=20, bar=12, stem=18),
    "hex_nut.obj": lambda: mesh_shapes.hex_nut(across_flats=24, thick=13, bore=14, bore_sides=24),
    "wedge.obj": lambda: mesh_shapes.wedge(length=60, tall=30, short=8, thickness=30),
}


def main() -> None:
    MESHES.mkdir(parents=True, exist_ok=True)
    for name, make in GENERATORS.items():
        mesh = make()
        assert mesh.is_volume, name
        text = mesh.export(file_type="obj", include_normals=False, include_texture=False).rstrip("\n") + "\n"
        (MESHES / name).write_text(text, encoding="utf-8", newline="\n")
        print(f"wrote {MESHES / name} ({len(mesh.faces)} faces, {mesh.volume:.1f} mm^3)")


if __name__ == "__main__":
    main()
