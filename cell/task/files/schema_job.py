"""File model of a job (``tasks/*.yaml``): which cell, which parts arrive, and what to do with each.

A job names its layout and part files by paths relative to itself (inside
the project: :mod:`cell.task.files.paths`); parts are then called by the names in
their files. Either ``sort`` rules send the fed parts to pallets (the
compiler picks the nest of each part), or ``assemble`` steps mate each part
with a fixture or with the part of an earlier step. Every goal has a rule for
its ẏ: ``ydot: apex | clear | vertical`` or an explicit ``ydot_mps``.

References between items (part and pose names, pallets, fixtures, steps)
need the other files and are checked by :func:`cell.task.compile.job.load_job`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, Strict, field_validator, model_validator

from cell.limits import MAX_SEED

from .fields import FieldError, FileModel, Name, Number, Positive, Text, exactly_one, raise_all, unique_names
from .fields import format_number as _num
from .schema_cell import Count, Placement

YdotWord = Literal["apex", "clear", "vertical"]


class _YdotRule(FileModel):
    """The ẏ rule of a goal: a word, or an explicit value (exactly one; default: the kind's default)."""

    ydot: YdotWord | None = Field(
        default=None,
        description="apex: ẏ = 0 (the top of the flight); clear: the largest clearance; vertical: the steepest "
        "approach the arm can reach. Or give ydot_mps.",
    )
    ydot_mps: Number | None = Field(default=None, description="An explicit vertical velocity at the goal [m/s] (or give ydot).")

    @model_validator(mode="after")
    def _one_rule(self) -> _YdotRule:
        if self.ydot is not None and self.ydot_mps is not None:
            raise FieldError(("ydot_mps",), "give only one of ydot / ydot_mps (also got ydot)")
        return self

    def rule(self, default: str) -> str | float:
        """The rule: a word, or the explicit ẏ [m/s]."""
        if self.ydot_mps is not None:
            return float(self.ydot_mps)
        return self.ydot or default


class FeedItem(FileModel):
    """One part arriving on the arm."""

    part: Name = Field(description="The part, by the name in its part file.")
    pose: Name | None = Field(default=None, description="The resting pose it arrives in (default: the part's first).")


class SequenceItem(FeedItem):
    """One part of an explicit sequence, optionally with the time it reaches the belt's end."""

    arrive_s: Number | None = Field(
        default=None, ge=0, le=1e6,
        description="When it reaches the belt's end, after production starts [s] (default: at the conveyor's rate, "
        "one every 60 / rate_per_min s from 0). Give it for every part or for none, in arrival order.",
    )


class MixItem(FeedItem):
    """One kind of arrival in a random feed, and how often it comes."""

    weight: Positive = Field(default=1.0, description="Relative frequency.")


class RandomFeed(FileModel):
    """A seeded random stream of arrivals: the same seed gives the same parts in the same order."""

    seed: Annotated[int, Strict(), Field(ge=0, le=MAX_SEED)] = Field(description="Seed of the random stream (numpy: not negative).")
    count: Count = Field(description="Number of parts.")
    mix: tuple[MixItem, ...] = Field(min_length=1, description="The kinds of arrival and their weights.")


class Feed(FileModel):
    """The parts the conveyor delivers, in order: an explicit sequence or a seeded random stream."""

    sequence: tuple[SequenceItem, ...] | None = Field(default=None, min_length=1, description="The parts in arrival order.")
    random: RandomFeed | None = Field(default=None, description="A seeded random stream (or give sequence).")

    @model_validator(mode="after")
    def _one_kind(self) -> Feed:
        errors = [e for e in [exactly_one(self, ("sequence", "random"))] if e]
        times = [it.arrive_s for it in self.sequence or ()]
        given = [t is not None for t in times]
        if any(given) and not all(given):
            first = given.index(False)
            errors.append(FieldError(("sequence", first, "arrive_s"), "required key missing (give arrive_s for every part or for none)"))
        elif all(given):
            for i in range(1, len(times)):
                if times[i] < times[i - 1]:
                    errors.append(FieldError(("sequence", i, "arrive_s"),
                                             f"must not be earlier than the part before ({_num(times[i - 1])} s; got {_num(times[i])})"))
                    break
        raise_all(errors)
        return self


class SortRule(_YdotRule):
    """Parts of this kind (and pose) may go to this pallet; the compiler picks the nest."""

    part: Name = Field(description="The part, by name.")
    pose: Name | None = Field(default=None, description="Only parts arriving in this resting pose (default: any).")
    pallet: Name = Field(description="The pallet, by its name in the layout.")


class AssembleStep(_YdotRule):
    """One throw that mates a part with a fixture or with the part of an earlier step."""

    name: Name = Field(description="Name of the step (later steps mate onto it by this name).")
    part: Name = Field(description="The part, by name.")
    pose: Name | None = Field(default=None, description="The resting pose it arrives in (default: the part's first).")
    onto: Name = Field(description="The mating target: a fixture of the layout, or an earlier step.")
    at: Placement = Field(
        description="The mated pose: where the part frame sits in the target's planar frame (for a fixture, as "
        "placed in the layout; for an earlier step, the frame that step placed its part with), and how it is turned."
    )


class JobFile(FileModel):
    """A job file (``tasks/*.yaml``)."""

    name: Name = Field(description="Name of the job.")
    layout: Text = Field(min_length=1, description="The layout file, relative to this job file; inside the project.")
    parts: tuple[Text, ...] = Field(min_length=1, description="Part files used, relative to this job file; inside the project.")
    feed: Feed | None = Field(
        default=None,
        description="The parts that arrive, in order. Required to sort; to assemble, default: each step's part in turn "
        "(if given, it must bring each step's part in step order).",
    )
    margin_mm: Number = Field(default=3.0, ge=0, description="Safety clearance every flight keeps from everything but its target [mm].")
    sort: tuple[SortRule, ...] | None = Field(default=None, min_length=1, description="Sorting rules (or give assemble).")
    assemble: tuple[AssembleStep, ...] | None = Field(default=None, min_length=1, description="Assembly steps, in order (or give sort).")

    @field_validator("assemble")
    @classmethod
    def _unique_steps(cls, steps: tuple[AssembleStep, ...] | None) -> tuple[AssembleStep, ...] | None:
        unique_names(steps, "step", "assemble")
        return steps

    @model_validator(mode="after")
    def _what_to_do(self) -> JobFile:
        errors = [e for e in [exactly_one(self, ("sort", "assemble"))] if e]
        if self.sort is not None and self.feed is None:
            errors.append(FieldError(("feed",), "required key missing (a sorting job sorts the parts its feed brings)"))
        raise_all(errors)
        return self


