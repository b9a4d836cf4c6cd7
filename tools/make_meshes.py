"""Generate the meshes of the part library (``parts/meshes/``), deterministically.

Run from anywhere: ``python tools/make_meshes.py``. Meshes are written in mm
(the part files say ``units: mm``), each centred on its centre of mass in the
part frame, so a regenerated file is byte-identical to the committed one.
"""

from __future__ import annotations

from pathlib import Path

import trimesh

MESHES = Path(__file__).resolve().parents[1] / "parts" / "meshes"


def block() -> trimesh.Trimesh:
    """The paper's wooden block: 60 × 30 × 30 mm along the part's x, y, z, centred on its CoM."""
    return trimesh.creation.box(extents=(60.0, 30.0, 30.0))


GENERATORS = {"block.obj": block}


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
