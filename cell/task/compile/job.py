"""Load a job file with everything it refers to, and check every reference at once.

A job is valid when its own file validates, its layout and part files load
(their problems are reported in their own files), and every name in it
refers to something that exists and fits: part and pose names, pallets,
fixtures and earlier steps; a part a pallet cannot hold, or could only hold
turned over (out of the throwing plane), is an error at the rule that sends
it there; so is a feed with more parts than the rules have nests for.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..files.axes import R_AP
from ..files.errors import CellInputError, capped, did_you_mean, message, referred
from ..files.load import load_part
from ..files.marked_yaml import Marks
from ..files.paths import resolve_reference
from ..files.plausibility import warn_part_on_arm
from ..files.read import PathLike, load_file
from ..files.schema_job import JobFile, SortRule
from ..files.specs import LayoutSpec, PartSpec
from ..files.units import MM
from ..geometry.layout_checks import load_layout
from ..geometry.scene import Nest, Placed, Scene, build_scene, goal_pose, held_extent, placed_on

Kind = tuple[str, str]  # a kind of arrival: (part name, resting pose)


@dataclass(frozen=True)
class Arrival:
    """One part the feed brings: its part name, its resting pose, and where the feed says so (for messages)."""

    part: str
    pose: str
    where: tuple = ()

    @property
    def kind(self) -> Kind:
        return (self.part, self.pose)


@dataclass(frozen=True)
class JobSpec:
    """A loaded, cross-checked job.

    Attributes
    ----------
    data : JobFile — the validated file (units as written).
    path : Path — the file, as given.
    layout : the loaded layout; ``scene`` its geometry.
    parts : part name → loaded part.
    feed : the parts in arrival order (a random feed expanded with its seed).
    routes : for each kind of arrival (part, pose), pallet → the first sort rule that sends it there
        without turning it over (empty for an assembly).
    """

    data: JobFile
    path: Path
    marks: Marks = field(repr=False, compare=False)
    layout: LayoutSpec = field(repr=False)
    parts: Mapping[str, PartSpec] = field(repr=False)
    scene: Scene = field(repr=False)
    feed: tuple[Arrival, ...]
    routes: Mapping[Kind, Mapping[str, SortRule]] = field(default_factory=lambda: MappingProxyType({}), repr=False)

    @property
    def name(self) -> str:
        return self.data.name

    @property
    def margin(self) -> float:
        """The safety clearance [m]."""
        return self.data.margin_mm * MM

    def rule_for(self, arrival: Arrival, nest: Nest) -> SortRule | None:
        """The sort rule that sends ``arrival`` into ``nest`` (None: none does)."""
        return self.routes.get(arrival.kind, {}).get(nest.pallet)


def expand_feed(data: JobFile, parts: Mapping[str, PartSpec]) -> tuple[Arrival, ...]:
    """The feed in arrival order; a random one drawn with its seed (numpy's default generator)."""
    def pose_of(item):
        part = parts.get(item.part)
        return item.pose or (part.pose_names[0] if part is not None else "")

    feed = data.feed
    if feed is None:  # an assembly without a feed: each step's part in turn
        return tuple(Arrival(s.part, pose_of(s), ("assemble", i)) for i, s in enumerate(data.assemble or ()))
    if feed.sequence is not None:
        return tuple(Arrival(it.part, pose_of(it), ("feed", "sequence", i)) for i, it in enumerate(feed.sequence))
    r = feed.random
    weights = np.array([m.weight for m in r.mix], float)
    draws = np.random.default_rng(r.seed).choice(len(r.mix), size=r.count, p=weights / weights.sum())
    return tuple(Arrival(r.mix[k].part, pose_of(r.mix[k]), ("feed", "random", "mix", int(k))) for k in draws)


def load_job(path: PathLike) -> JobSpec:
    """Load and cross-check a job file; :class:`CellInputError` with every problem found, in every file."""
    loaded = load_file(path, JobFile)
    data, source, marks = loaded.data, loaded.source, loaded.marks
    errors: list[tuple[tuple, str]] = []
    elsewhere: list[str] = []

    def fail() -> CellInputError:
        found = sorted(((marks.at(h), message(source, marks.at(h), h, w)) for h, w in errors), key=lambda m: m[0])
        return CellInputError(capped(source, [line for _, line in found] + elsewhere))

    layout = None
    ref, why = resolve_reference(source, data.layout, "layout file")
    if why:
        errors.append((("layout",), why))
    else:
        try:
            layout = load_layout(ref)
        except CellInputError as e:
            elsewhere.extend(referred(e.errors, source, marks.at(("layout",)), ("layout",)))
    parts: dict[str, PartSpec] = {}
    for i, rel in enumerate(data.parts):
        ref, why = resolve_reference(source, rel, "part file")
        if why:
            errors.append((("parts", i), why))
            continue
        try:
            part = load_part(ref)
        except CellInputError as e:
            elsewhere.extend(referred(e.errors, source, marks.at(("parts", i)), ("parts", i)))
            continue
        if part.name in parts:
            errors.append((("parts", i), f"two part files name their part {part.name!r}"))
        parts[part.name] = part
    if layout is None or len(parts) < len(data.parts):
        raise fail()
    for i, part in enumerate(parts.values()):  # the part on this arm and plant: warnings (errors with --strict)
        warn_part_on_arm(layout, part, (source, marks.at(("parts", i)), ("parts", i)))

    scene = build_scene(layout)
    _check_feed(data, parts, errors)
    feed = expand_feed(data, parts)
    routes = {}
    if data.sort is not None:
        routes = _check_sort(data, parts, scene, feed, errors)
    else:
        _check_assemble(data, parts, scene, feed, errors)
    if errors:
        raise fail()
    routes = MappingProxyType({kind: MappingProxyType(to) for kind, to in routes.items()})
    return JobSpec(data, Path(os.fspath(path)), marks, layout, MappingProxyType(parts), scene, feed, routes)


def _part_ref(parts, name: str, pose: str | None, here: tuple, errors) -> PartSpec | None:
    part = parts.get(name)
    if part is None:
        errors.append((here + ("part",), f"unknown part {name!r} ({did_you_mean(name, list(parts), 'parts')})"))
        return None
    if pose is not None and pose not in part.pose_names:
        errors.append((here + ("pose",), f"part {name!r} has no resting pose {pose!r} ({did_you_mean(pose, list(part.pose_names), 'poses')})"))
        return None
    return part


def _check_feed(data: JobFile, parts, errors) -> None:
    feed = data.feed
    if feed is None:
        return
    items = [(("feed", "sequence", i), it) for i, it in enumerate(feed.sequence or ())]
    items += [(("feed", "random", "mix", i), it) for i, it in enumerate(feed.random.mix if feed.random else ())]
    for here, item in items:
        _part_ref(parts, item.part, item.pose, here, errors)


def _turns_over(part: PartSpec, pose: str, R_FP: np.ndarray) -> bool:
    """True when a part resting in ``pose`` would have to turn out of the plane to sit with rotation R_FP."""
    M = R_FP @ R_AP(part.pose(pose)).T
    return abs(M[2, 2] - 1.0) > 1e-6


def _check_sort(data: JobFile, parts, scene: Scene, feed, errors) -> dict[Kind, dict[str, SortRule]]:
    """Every sort rule and arrival checked; the routes of every kind of arrival (see :attr:`JobSpec.routes`)."""
    pallets = {p.name: p for p in scene.pallets}
    rules = _usable_rules(data, parts, pallets, errors)
    if len(rules) < len(data.sort):
        return {}
    routes, flipped = _routes(feed, rules, pallets)
    for arrival in feed:
        if not routes[arrival.kind]:
            turned = flipped[arrival.kind]
            what = ("; ".join(turned) + ", and a planar throw cannot turn a part over") if turned else \
                "no rule names this part and pose"
            errors.append((arrival.where, f"no sort rule can take {arrival.part} arriving {arrival.pose!r}: {what}"))
    if not errors:
        _enough_nests(feed, routes, scene, errors)
    return routes


def _usable_rules(data: JobFile, parts, pallets, errors) -> list[tuple[int, SortRule, PartSpec]]:
    """(index, rule, part) of every rule whose part, pose and pallet exist and whose pallet's pockets fit the part."""
    rules = []
    for i, rule in enumerate(data.sort):
        here = ("sort", i)
        part = _part_ref(parts, rule.part, rule.pose, here, errors)
        if rule.pallet not in pallets:
            names = list(pallets) or ["(the layout has none)"]
            errors.append((here + ("pallet",), f"unknown pallet {rule.pallet!r} ({did_you_mean(rule.pallet, names, 'pallets')})"))
            continue
        if part is None:
            continue
        nest = pallets[rule.pallet].nests[0]
        width, _ = held_extent(part, nest)
        if width > nest.width + 1e-9:
            errors.append((here + ("pallet",), f"{part.name} does not fit the pockets of {rule.pallet}: {width * 1e3:.1f} mm "
                                               f"across as held, the mouth is {nest.width * 1e3:.1f} mm"))
            continue
        rules.append((i, rule, part))
    return rules


def _routes(feed, rules, pallets) -> tuple[dict[Kind, dict[str, SortRule]], dict[Kind, list[str]]]:
    """For each kind of arrival, pallet → the first rule that sends it there without turning it over; and the rules
    that would turn it over. Worked out once per part and pose, not per arrival (a feed of 1000 and 2000 rules took
    minutes)."""
    routes: dict[Kind, dict[str, SortRule]] = {}
    flipped: dict[Kind, list[str]] = {}
    for arrival in feed:
        if arrival.kind in routes:
            continue
        routes[arrival.kind], flipped[arrival.kind] = {}, []
        for i, rule, part in rules:
            if rule.part != arrival.part or rule.pose not in (None, arrival.pose):
                continue
            if _turns_over(part, arrival.pose, pallets[rule.pallet].nests[0].R_NP):
                flipped[arrival.kind].append(f"sort[{i}] ({rule.pallet} holds it the other face up)")
            else:
                routes[arrival.kind].setdefault(rule.pallet, rule)
    return routes, flipped


def _enough_nests(feed, routes, scene: Scene, errors) -> None:
    """A feed with more parts than the rules have nests for is an error at the feed."""
    nests = scene.nests
    allowed = np.array([[n.pallet in routes[a.kind] for n in nests] for a in feed], bool).reshape(len(feed), len(nests))
    rows, cols = linear_sum_assignment(-allowed.astype(float))
    placed = int(allowed[rows, cols].sum())
    if placed < len(feed):
        errors.append((("feed",), f"the feed brings {len(feed)} parts but the sort rules have nests for only {placed} of them "
                                  f"({len(nests)} nests in {len(scene.pallets)} pallets)"))


def _check_assemble(data: JobFile, parts, scene: Scene, feed, errors) -> None:
    targets: dict[str, Placed] = {f.name: f for f in scene.fixtures}
    fixtures = set(targets)
    steps = [s.name for s in data.assemble]
    if data.feed is not None:
        if len(feed) != len(steps):
            errors.append((("feed",), f"an assembly takes one fed part per step: {len(steps)} steps, the feed brings {len(feed)}"))
    for i, step in enumerate(data.assemble):
        here = ("assemble", i)
        arrival = feed[i] if i < len(feed) else None
        if data.feed is not None and arrival is not None:
            errors.extend(_feed_brings(step, arrival))
        part = _part_ref(parts, step.part, step.pose, here, errors)
        if step.name in fixtures:
            errors.append((here + ("name",), f"{step.name!r} is already the name of a fixture"))
        target = targets.get(step.onto)
        if target is None:
            later = step.onto in steps[i:]
            hint = f"{step.onto!r} is this step or a later one" if later else did_you_mean(step.onto, [*fixtures, *steps[:i]], "targets")
            errors.append((here + ("onto",), f"must be a fixture or an earlier step ({hint})"))
        if part is None or target is None:
            continue
        placed = placed_on(part, target.X_WF, step.at, step.name)
        pose = arrival.pose if arrival is not None else part.pose_names[0]
        if goal_pose(placed, R_AP(part.pose(pose))) is None:
            errors.append((here + ("at",), f"{part.name} arriving {pose!r} would have to turn over to sit like this "
                                           f"(a planar throw keeps the face it shows the viewer)"))
        targets[step.name] = placed


def _feed_brings(step, arrival: Arrival) -> list[tuple[tuple, str]]:
    """The problem, if any, with the part the feed brings for an assembly step (the wrong part, or the wrong pose)."""
    if arrival.part != step.part:
        return [(arrival.where + ("part",), f"step {step.name!r} needs {step.part}, the feed brings {arrival.part}")]
    if step.pose is not None and arrival.pose != step.pose:
        return [(arrival.where + ("pose",), f"step {step.name!r} takes {step.part} in pose {step.pose!r}, "
                                            f"the feed brings it {arrival.pose!r}")]
    return []
