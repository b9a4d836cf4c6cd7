"""The rest of the cell in the plant: pallets, fixtures, obstacles and the parts already placed.

A :class:`CellWorld` is a :class:`~cell.sim.world.World` whose every build
(every trial: the part is put back on the arm) also builds the cell around
the arm, as the cell is at that part's turn: static boxes for pallets (their
pockets, walls and ledges as a union of boxes), fixtures, obstacles and the
conveyor, and the parts placed by earlier throws, at the poses they came to
rest in. The description comes in as plain world-frame data
(:class:`CellContents`): this module knows nothing of layouts or jobs
(:mod:`cell.run.scene3d` converts them).

Contact: every cell body carries the layout's landing friction,
restitution, stiffness and damping (PyBullet multiplies friction and
restitution with the thrown part's 1 and 1, and puts the stiffness in series
with the part's rigid 1e12 N/m). Compliance matters: against a rigid body the
part's own 1e12 N/m with no damping makes every landing bounce (measured: all
three blocks of the sorting job thrown out of their nests); 35 N/mm with
150 N s/m per point, over-damped for a 30 g part, lands them still.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cell.model import frames

from .part import collision_pieces
from .record import PartOnArm
from .spec import PartBody, PlantSpec
from .world import LINK_NAMES, World, collision_shape, pybullet


@dataclass(frozen=True)
class Box3:
    """A box in the world: centre (3,) m, orientation quaternion (4,) (x, y, z, w), half extents (3,) m."""

    center: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    half_extents: tuple[float, float, float]


@dataclass(frozen=True)
class StaticBody:
    """A fixed body of the cell made of boxes; ``kind`` is pallet, fixture, obstacle or conveyor."""

    name: str
    kind: str
    boxes: tuple[Box3, ...]


@dataclass(frozen=True, eq=False)
class PlacedBody:
    """A part in the cell: its base frame (CoM, part axes P) at ``position`` (3,) m with R_WP as ``quat`` (4,).

    ``dynamic`` False builds it fixed (a fixture, or a placed part during
    learning trials, which must not touch it); True lets a landing push it.
    """

    name: str
    part: PartBody = field(repr=False)
    position: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    dynamic: bool = False


@dataclass(frozen=True)
class CellContents:
    """Everything around the arm, and the contact properties of a landing."""

    statics: tuple[StaticBody, ...] = ()
    placed: tuple[PlacedBody, ...] = ()
    friction: float = 0.8
    restitution: float = 0.0
    stiffness: float | None = 3.5e4  # N/m per contact point (None: PyBullet's rigid contact)
    damping: float = 150.0  # N s/m per contact point


def true_inertia(spec: PlantSpec, part: PartBody) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass [kg], principal moments (3,) [kg m²], R_PI (3, 3)) of the part as it really is."""
    mass = part.mass * spec.part_error.mass_factor
    inertia = np.asarray(part.inertia, float) * spec.part_error.inertia_factor
    off = inertia - np.diag(np.diag(inertia))
    if np.max(np.abs(off)) <= 1e-9 * np.max(np.abs(inertia)):
        return mass, np.diag(inertia).copy(), np.eye(3)
    eigvals, eigvecs = np.linalg.eigh(inertia)
    if np.linalg.det(eigvecs) < 0:
        eigvecs[:, 0] *= -1
    return mass, eigvals, eigvecs


def part_shape(client, part: PartBody) -> int:
    """A PyBullet collision shape of the part about its CoM, as :class:`World` builds it."""
    kind, pieces = collision_pieces(part)
    return collision_shape(client, part, kind, pieces)


class CellWorld(World):
    """A :class:`World` that also holds the cell around the arm (rebuilt with every trial).

    ``names`` maps (body id, link index) of everything in the world to a name:
    the arm's links (``arm``, ``plate``, ``outer_stopper``, ``inner_stopper``),
    the cell's bodies by their names.
    """

    def __init__(self, spec: PlantSpec, part: PartBody, contents: CellContents):
        super().__init__(spec, part)
        self.contents = contents
        self.body_names: dict[int, str] = {}
        self.placed_ids: dict[str, int] = {}

    def build(self, radius: float, theta0: float, part_offset=None) -> PartOnArm:
        placement = super().build(radius, theta0, part_offset)
        self.body_names = {self.part_id: self.part.name}
        self.placed_ids = {}
        for body in self.contents.statics:
            self.body_names[self._static(body)] = body.name
        for placed in self.contents.placed:
            bid = self._placed(placed)
            self.body_names[bid] = placed.name
            self.placed_ids[placed.name] = bid
        return placement

    def name_of(self, body: int, link: int) -> str:
        if body == self.arm_id:
            return LINK_NAMES.get(link, "arm")
        return self.body_names.get(body, f"body {body}")

    def _contact_kwargs(self) -> dict:
        c = self.contents
        kwargs = dict(lateralFriction=c.friction, restitution=c.restitution, spinningFriction=0.0, rollingFriction=0.0)
        if c.stiffness is not None:
            kwargs.update(contactStiffness=c.stiffness, contactDamping=c.damping)
        return kwargs

    def _static(self, body: StaticBody) -> int:
        p = self.client
        n = len(body.boxes)
        shape = p.createCollisionShapeArray(
            [pybullet.GEOM_BOX] * n,
            halfExtents=[list(b.half_extents) for b in body.boxes],
            collisionFramePositions=[list(b.center) for b in body.boxes],
            collisionFrameOrientations=[list(b.quat) for b in body.boxes],
        )
        bid = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape, baseVisualShapeIndex=-1,
                                basePosition=[0.0, 0.0, 0.0])
        p.changeDynamics(bid, -1, **self._contact_kwargs())
        return bid

    def _placed(self, placed: PlacedBody) -> int:
        p = self.client
        mass, diagonal, R_PI = true_inertia(self.spec, placed.part)
        bid = p.createMultiBody(
            baseMass=mass if placed.dynamic else 0.0,
            baseCollisionShapeIndex=part_shape(p, placed.part),
            baseVisualShapeIndex=-1,
            basePosition=list(placed.position),
            baseOrientation=list(placed.quat),
            baseInertialFramePosition=[0.0, 0.0, 0.0],
            baseInertialFrameOrientation=list(frames.quaternion_from_matrix(R_PI)),
        )
        kwargs = self._contact_kwargs()
        if collision_pieces(placed.part)[0] == "hulls":
            kwargs.update(collisionMargin=0.0)  # as the thrown part (cell.sim.part)
        if placed.dynamic:
            kwargs.update(mass=mass, localInertiaDiagonal=list(diagonal), linearDamping=0.0, angularDamping=0.0)
        p.changeDynamics(bid, -1, **kwargs)
        return bid

    def placed_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) of a placed part's CoM and R_WP (3, 3), now."""
        bid = self.placed_ids[name]
        pos, quat = self.client.getBasePositionAndOrientation(bid)
        part = next(pl.part for pl in self.contents.placed if pl.name == name)
        _, _, R_PI = true_inertia(self.spec, part)
        return np.asarray(pos, float), frames.matrix_from_quaternion(quat) @ R_PI.T



def cell_plant(spec: PlantSpec, part: PartBody, contents: CellContents):
    """A :class:`~cell.sim.plant.Plant` whose world is a :class:`CellWorld` (throw, measure, close as usual)."""
    from .plant import Plant

    plant = Plant.__new__(Plant)  # Plant.__init__ would open a plain World's client first
    plant.spec, plant.part, plant.world = spec, part, CellWorld(spec, part, contents)
    return plant
