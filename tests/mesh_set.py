"""The generated set of meshes (``tools/mesh_shapes.py``) as part files in a project of their own, for the tests.

Each shape is written as a user would bring it: an STL in mm (trimesh's export), a part file naming it with one
resting pose, density 700 kg/m³.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import mesh_shapes  # noqa: E402

GENERATED = mesh_shapes.GENERATED
ACCEPTED = tuple(g for g in GENERATED if g.refused is None)
REFUSED = tuple(g for g in GENERATED if g.refused is not None)


def write_part(project: Path, g) -> Path:
    """parts/<name>.yaml and parts/meshes/<name>.stl under ``project``; the part file's path."""
    meshes = project / "parts" / "meshes"
    meshes.mkdir(parents=True, exist_ok=True)
    g.mesh().export(meshes / f"{g.name}.stl")
    path = project / "parts" / f"{g.name}.yaml"
    path.write_text(f"name: {g.name}\ndensity_kgpm3: 700\nmesh: {{file: meshes/{g.name}.stl, units: mm}}\n"
                    f"resting_poses:\n  - {{name: rest, down: \"{g.down}\", outward: \"{g.outward}\"}}\n")
    return path
