"""Foxglove messages from plain numbers: scene entities, frame transforms, events, images.

Every pose sets its quaternion (an unset protobuf quaternion is 0, 0, 0, 0,
which Foxglove cannot draw), every primitive its colour with alpha, every
cube its size. Meshes go as triangle lists in the part's own frame (no STL
file, so no up-axis convention to get wrong). Positions in m, quaternions
(x, y, z, w), times in ns.
"""

from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TriangleListPrimitive_pb2 import TriangleListPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

LEVELS = {"debug": Log.Level.DEBUG, "info": Log.Level.INFO, "warning": Log.Level.WARNING, "error": Log.Level.ERROR}
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def stamp(t_ns: int) -> Timestamp:
    ts = Timestamp()
    ts.FromNanoseconds(int(t_ns))
    return ts


def color(rgba) -> Color:
    r, g, b, a = (float(v) for v in rgba)
    return Color(r=r, g=g, b=b, a=a)


def pose(position=(0.0, 0.0, 0.0), quat=IDENTITY) -> Pose:
    x, y, z = (float(v) for v in position)
    qx, qy, qz, qw = (float(v) for v in quat)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def cube(position, quat, size, rgba) -> CubePrimitive:
    sx, sy, sz = (float(v) for v in size)
    return CubePrimitive(pose=pose(position, quat), size=Vector3(x=sx, y=sy, z=sz), color=color(rgba))


def triangles(vertices, faces, rgba) -> TriangleListPrimitive:
    """A mesh as a triangle list: vertices (n, 3) m in the entity's frame, faces (f, 3) indices."""
    v = np.asarray(vertices, float)
    return TriangleListPrimitive(
        pose=pose(), points=[Point3(x=float(a), y=float(b), z=float(c)) for a, b, c in v],
        color=color(rgba), indices=[int(i) for i in np.asarray(faces, int).ravel()],
    )


def line_strip(points, rgba, thickness: float = 0.002) -> LinePrimitive:
    p = np.asarray(points, float)
    return LinePrimitive(
        type=LinePrimitive.Type.LINE_STRIP, pose=pose(), thickness=float(thickness), scale_invariant=False,
        points=[Point3(x=float(a), y=float(b), z=float(c)) for a, b, c in p], color=color(rgba),
    )


def entity(t_ns: int, frame_id: str, entity_id: str, cubes=(), meshes=(), lines=(), frame_locked: bool = False,
           metadata: dict | None = None) -> SceneEntity:
    e = SceneEntity(timestamp=stamp(t_ns), frame_id=frame_id, id=entity_id, frame_locked=frame_locked)
    e.cubes.extend(cubes)
    e.triangles.extend(meshes)
    e.lines.extend(lines)
    for k, v in (metadata or {}).items():
        kv = e.metadata.add()
        kv.key, kv.value = str(k), str(v)
    return e


def scene_update(entities=(), deletions=(), t_ns: int = 0, clear: bool = False) -> SceneUpdate:
    """Entities to add or replace, and ids of entities to delete; ``clear``: first delete all the topic shows.

    The viewer applies the deletions before the entities, so ``clear`` makes
    the message the topic's whole state.
    """
    u = SceneUpdate()
    u.entities.extend(entities)
    if clear:
        u.deletions.append(SceneEntityDeletion(timestamp=stamp(t_ns), type=SceneEntityDeletion.Type.ALL))
    for entity_id in deletions:
        u.deletions.append(SceneEntityDeletion(timestamp=stamp(t_ns), type=SceneEntityDeletion.Type.MATCHING_ID, id=entity_id))
    return u


def frame_transforms(t_ns: int, transforms) -> FrameTransforms:
    """``transforms``: iterable of (parent, child, translation (3,), quaternion (4,))."""
    out = FrameTransforms()
    ts = stamp(t_ns)
    for parent, child, p, q in transforms:
        x, y, z = (float(v) for v in p)
        qx, qy, qz, qw = (float(v) for v in q)
        out.transforms.append(FrameTransform(
            timestamp=ts, parent_frame_id=parent, child_frame_id=child,
            translation=Vector3(x=x, y=y, z=z), rotation=Quaternion(x=qx, y=qy, z=qz, w=qw),
        ))
    return out


def frame_transforms_of(transforms) -> FrameTransforms:
    """A FrameTransforms message of FrameTransform messages built before (copied in, each with its own time)."""
    out = FrameTransforms()
    out.transforms.extend(transforms)
    return out


def log_event(t_ns: int, level: str, name: str, message: str) -> Log:
    return Log(timestamp=stamp(t_ns), level=LEVELS[level], name=name, message=message)


def image(t_ns: int, frame_id: str, data: bytes, fmt: str) -> CompressedImage:
    return CompressedImage(timestamp=stamp(t_ns), frame_id=frame_id, data=data, format=fmt)
