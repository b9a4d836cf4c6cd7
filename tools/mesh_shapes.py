"""Closed meshes of parts, built with trimesh as a user would: the shipped library's and the generated test set.

Every builder returns a watertight mesh in mm, in the part frame P. Plate-like
shapes lie in the part's x–z plane (the throwing plane in the pose
``{down: -z, outward: +x}``) and are extruded along y, like the H and T of
:mod:`cell.task.files.mesh`. ``tools/make_meshes.py`` writes the shipped ones
(``parts/meshes/``); the tests and ``tools/bench_decompose.py`` use
:data:`GENERATED` — prisms of 3–8 sides, a wedge, an L, a U, an H, a T, a
chamfered block, a chamfered bracket, a V-block, a hexagonal nut, and the
shapes a plate cannot hold in the pose asked for (a cylinder on its side, a
hexagonal prism on a corner, a pyramid on its apex, an L on the end of its
short leg).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from cell.task.files.mesh import extrude


def prism(outline_xz, thickness: float) -> trimesh.Trimesh:
    """The CCW (x, z) outline [mm] extruded along y by ``thickness`` [mm], centred on its bounding box."""
    outline = np.asarray(outline_xz, float)
    mesh = extrude(outline, thickness)
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    return mesh


def regular_prism(sides: int, circumradius: float = 20.0, thickness: float = 30.0) -> trimesh.Trimesh:
    """A regular polygon in x–z with one side flat at the bottom (−z), extruded along y."""
    start = -np.pi / 2 - np.pi / sides  # the bottom side straddles −z
    a = start + 2 * np.pi * np.arange(sides) / sides
    return prism(np.column_stack([circumradius * np.cos(a), circumradius * np.sin(a)]), thickness)


def block(x=60.0, y=30.0, z=30.0) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=(x, y, z))


def wedge(length=60.0, tall=30.0, short=8.0, thickness=30.0) -> trimesh.Trimesh:
    """A ramp: flat bottom, the top sloping from ``tall`` at −x to ``short`` at +x."""
    return prism([(0, 0), (length, 0), (length, short), (0, tall)], thickness)


def l_bracket(long=60.0, tall=40.0, leg=12.0, thickness=30.0) -> trimesh.Trimesh:
    """An L: a long leg along x at the bottom, a short one up along z at −x."""
    return prism([(0, 0), (long, 0), (long, leg), (leg, leg), (leg, tall), (0, tall)], thickness)


def chamfered_bracket(long=60.0, tall=40.0, leg=12.0, gusset=14.0, thickness=30.0) -> trimesh.Trimesh:
    """An L whose inner corner is filled by a 45° gusset (a concave part with slanted faces)."""
    return prism([(0, 0), (long, 0), (long, leg), (leg + gusset, leg), (leg, leg + gusset), (leg, tall), (0, tall)],
                 thickness)


def u_channel(width=60.0, height=30.0, wall=10.0, floor=10.0, thickness=30.0) -> trimesh.Trimesh:
    """A U opening up (+z)."""
    w = width
    return prism([(0, 0), (w, 0), (w, height), (w - wall, height), (w - wall, floor), (wall, floor), (wall, height),
                  (0, height)], thickness)


def v_block(width=60.0, height=30.0, depth=12.0, mouth=30.0, thickness=30.0) -> trimesh.Trimesh:
    """A block with a 90°-ish V-groove along y in its top face."""
    w, m = width, mouth / 2
    return prism([(0, 0), (w, 0), (w, height), (w / 2 + m, height), (w / 2, height - depth), (w / 2 - m, height),
                  (0, height)], thickness)


def letter_h(width=50.0, height=50.0, thickness=20.0, leg=12.0, bar=12.0) -> trimesh.Trimesh:
    """The assembly demo's H (parts/h_part.yaml): legs along z, a crossbar centred on their height."""
    w, h, b = width / 2, height / 2, bar / 2
    i = w - leg
    return prism([(-w, -h), (-i, -h), (-i, -b), (i, -b), (i, -h), (w, -h), (w, h), (i, h), (i, b), (-i, b), (-i, h),
                  (-w, h)], thickness)


def letter_t(width=50.0, height=29.0, thickness=20.0, bar=12.0, stem=18.0) -> trimesh.Trimesh:
    """The assembly demo's T (parts/t_part.yaml): a bar on top (+z), a stem below it."""
    w, h, s = width / 2, height / 2, stem / 2
    z = h - bar
    return prism([(-s, -h), (s, -h), (s, z), (w, z), (w, h), (-w, h), (-w, z), (-s, z)], thickness)


def chamfered_block(x=60.0, y=30.0, z=30.0, chamfer=5.0) -> trimesh.Trimesh:
    """A block with every edge chamfered by ``chamfer`` at 45° (convex)."""
    half = np.array([x, y, z]) / 2
    points = []
    for k in range(3):  # each face's inset rectangle: the hull of the 3 × 8 points is the chamfered block
        for s in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3):
            p = s * half
            p[(k + 1) % 3] -= s[(k + 1) % 3] * chamfer
            p[(k + 2) % 3] -= s[(k + 2) % 3] * chamfer
            points.append(p)
    return trimesh.convex.convex_hull(np.array(points))


def hex_nut(across_flats=24.0, thick=13.0, bore=13.0, bore_sides=24) -> trimesh.Trimesh:
    """A hexagonal nut lying flat (its axis along z), a corner toward +x, two flats facing ±y, a round bore."""
    apothem = across_flats / 2
    a = 2 * np.pi * np.arange(bore_sides) / bore_sides  # bore_sides a multiple of 6: the corners are samples
    mid = (np.floor(a / (np.pi / 3)) + 0.5) * np.pi / 3  # the direction of the flat each sample lies on
    d = np.column_stack([np.cos(a), np.sin(a)])
    outer = d * (apothem / np.cos(a - mid))[:, None]
    inner = d * (bore / 2)
    n, z0, z1 = bore_sides, -thick / 2, thick / 2
    v = np.vstack([np.column_stack([r, np.full(n, z)]) for r, z in ((outer, z0), (inner, z0), (outer, z1), (inner, z1))])
    OB, IB, OT, IT = 0, n, 2 * n, 3 * n
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [(OB + i, IB + j, OB + j), (OB + i, IB + i, IB + j)]  # bottom annulus, facing −z
        faces += [(OT + i, OT + j, IT + j), (OT + i, IT + j, IT + i)]  # top annulus, facing +z
        faces += [(OB + i, OB + j, OT + j), (OB + i, OT + j, OT + i)]  # the flats
        faces += [(IB + i, IT + j, IB + j), (IB + i, IT + i, IT + j)]  # the bore, facing the axis
    return trimesh.Trimesh(v, np.array(faces), process=True)


def cylinder(radius=15.0, length=60.0, sections=32, axis="y") -> trimesh.Trimesh:
    """A cylinder (``sections`` sides) along ``axis``; a vertex, not a side, at the bottom (−z)."""
    mesh = trimesh.creation.cylinder(radius=radius, height=length, sections=sections)  # along z, a vertex at +x
    turn = {"x": trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]),  # +x vertex → −z
            "y": trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]) @
                 trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1])}[axis]
    mesh.apply_transform(turn)
    return mesh


def pyramid(base=40.0, height=30.0) -> trimesh.Trimesh:
    """A square pyramid, apex down (−z)."""
    b = base / 2
    return trimesh.convex.convex_hull(np.array([[-b, -b, height], [b, -b, height], [b, b, height], [-b, b, height],
                                                [0, 0, 0]], float))


@dataclass(frozen=True)
class Generated:
    """One shape of the generated set: its mesh [mm], the pose asked for, and what ``cell validate`` must say."""

    name: str
    build: object  # () -> trimesh.Trimesh, mm
    down: str = "-z"
    outward: str = "+x"
    refused: str | None = None  # a word of the reason cell validate gives, or None: accepted

    def mesh(self) -> trimesh.Trimesh:
        return self.build()


GENERATED: tuple[Generated, ...] = (
    *(Generated(f"prism{n}", (lambda n=n: regular_prism(n))) for n in range(3, 9)),
    Generated("wedge", wedge),
    Generated("l_bracket", l_bracket),
    Generated("u_channel", u_channel),
    Generated("letter_h", letter_h),
    Generated("letter_t_inverted", letter_t, down="+z", outward="-x"),
    Generated("chamfered_block", chamfered_block),
    Generated("chamfered_bracket", chamfered_bracket),
    Generated("v_block", v_block),
    Generated("hex_nut", hex_nut, outward="+x"),
    # what no plate holds in the pose asked for
    Generated("cylinder_across", lambda: cylinder(axis="y"), refused="edge"),
    Generated("cylinder_along", lambda: cylinder(axis="x"), refused="edge"),
    Generated("hex_on_corner", lambda: regular_prism(6), down="-x", outward="+z", refused="edge"),
    Generated("pyramid_on_apex", pyramid, refused="vertex"),
    Generated("l_on_short_leg", l_bracket, down="+x", outward="+z", refused="tip"),
)
