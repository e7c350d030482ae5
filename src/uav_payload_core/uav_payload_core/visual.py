"""What the suite draws, without ROS: marker shapes (visualization_msgs/Marker in spirit) and the
transforms world -> uav_body -> payload, from the one model. The sim, the estimator and the
controller turn these into messages, and the view export into CDR.

Frames: world is z up (REP 103), the motion in its y-z plane; the roll phi turns about the world x
axis. uav_body: at the UAV, rolled by phi; payload: at the payload, turned by theta (its -z axis
along the link, away from the UAV).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .contract import BODY_FRAME, WORLD_FRAME
from .layout import PHI, THETA, Y, Z
from .model import Params, payload_position

PAYLOAD_FRAME = 'payload'
#: visualization_msgs/Marker types used here.
CUBE, SPHERE, LINE_STRIP, SPHERE_LIST, TEXT_VIEW_FACING = 1, 2, 4, 7, 9
ARM_HALF_SPAN_M = 0.3
BODY_SIZE_M = (0.06, 0.2, 0.06)
PAYLOAD_DIAMETER_M = 0.12


@dataclass(frozen=True)
class Shape:
    """One marker: namespace and id (how RViz and Foxglove replace it), type, position (x, y, z) and
    orientation (x, y, z, w) in the world frame, scale (x, y, z), colour (r, g, b, a), points and
    their colours (line strips, sphere lists), text, lifetime (s)."""

    ns: str
    id: int
    type: int
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    points: tuple[tuple[float, float, float], ...] = ()
    colors: tuple[tuple[float, float, float, float], ...] = ()
    text: str = ''
    lifetime_s: float = 0.5
    frame_locked: bool = True


@dataclass(frozen=True)
class Transform:
    """parent -> child: translation (x, y, z) and rotation (x, y, z, w)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


def roll(angle_rad: float) -> tuple[float, float, float, float]:
    """The quaternion (x, y, z, w) of a turn about the x axis."""
    return (math.sin(angle_rad / 2.0), 0.0, 0.0, math.cos(angle_rad / 2.0))


def _world(y: float, z: float) -> tuple[float, float, float]:
    return (0.0, float(y), float(z))


def vehicle(x, params: Params, ns: str = '', alpha: float = 1.0) -> list[Shape]:
    """The UAV body rolled by phi, its two rotors at the arm tips, the link and the payload at the
    model's payload position, for a state x (8,). ns prefixes the namespaces (the estimate's ghost)."""
    y, z, phi = float(x[Y]), float(x[Z]), float(x[PHI])
    py, pz = payload_position(x, params)
    c, s = math.cos(phi), math.sin(phi)
    tips = tuple(_world(y + side * ARM_HALF_SPAN_M * c, z + side * ARM_HALF_SPAN_M * s) for side in (-1.0, 1.0))
    return [
        Shape(f'{ns}uav', 0, CUBE, _world(y, z), roll(phi), (BODY_SIZE_M[0], 2 * ARM_HALF_SPAN_M, BODY_SIZE_M[2]),
              (0.15, 0.15, 0.2, alpha)),
        Shape(f'{ns}uav', 1, SPHERE_LIST, scale=(0.12, 0.12, 0.03), color=(0.2, 0.5, 0.9, alpha), points=tips),
        Shape(f'{ns}link', 0, LINE_STRIP, scale=(0.015, 0.0, 0.0), color=(0.5, 0.5, 0.5, alpha),
              points=(_world(y, z), _world(py, pz))),
        Shape(f'{ns}payload', 0, SPHERE, _world(py, pz), scale=(PAYLOAD_DIAMETER_M,) * 3, color=(1.0, 0.55, 0.1, alpha)),
    ]


def trail(payload_positions, color=(1.0, 0.55, 0.1)) -> Shape:
    """The payload's recent positions [(y, z), ...], oldest first, fading out towards the oldest."""
    n = len(payload_positions)
    points = tuple(_world(py, pz) for py, pz in payload_positions)
    colors = tuple((*color, 0.8 * (k + 1) / n) for k in range(n))
    return Shape('trail', 0, LINE_STRIP, scale=(0.01, 0.0, 0.0), color=(*color, 0.8), points=points, colors=colors)


def label(x, t_s: float, status: str) -> Shape:
    """Text above the UAV: time, payload angle, and the vehicle's status."""
    return Shape('text', 0, TEXT_VIEW_FACING, _world(float(x[Y]), float(x[Z]) + 0.35), scale=(0.0, 0.0, 0.12),
                 color=(1.0, 1.0, 1.0, 1.0), text=f't {t_s:.2f} s  theta {float(x[THETA]):+.3f} rad  {status}')


def target(yz, ns: str, color) -> Shape:
    """A sphere where a setpoint or a reference puts the UAV."""
    return Shape(ns, 0, SPHERE, _world(yz[0], yz[1]), scale=(0.1, 0.1, 0.1), color=color)


def reference(x_ref, params: Params) -> list[Shape]:
    """The reference's UAV and payload positions (translucent green) for a reference state x_ref (8,)."""
    py, pz = payload_position(x_ref, params)
    return [target((x_ref[Y], x_ref[Z]), 'reference', (0.1, 0.8, 0.2, 0.5)),
            Shape('reference', 1, SPHERE, _world(py, pz), scale=(0.08,) * 3, color=(0.1, 0.8, 0.2, 0.5))]


def setpoint(yz) -> Shape:
    """The setpoint (translucent red)."""
    return target(yz, 'setpoint', (0.9, 0.1, 0.1, 0.6))


def transforms(x, params: Params) -> list[Transform]:
    """world -> uav_body (at the UAV, rolled by phi) -> payload (at the payload, turned by theta)."""
    y, z, phi, theta = float(x[Y]), float(x[Z]), float(x[PHI]), float(x[THETA])
    # the payload's offset l (sin theta, -cos theta) from the UAV, in the body's rolled axes
    dy, dz = params.l * math.sin(theta), -params.l * math.cos(theta)
    c, s = math.cos(phi), math.sin(phi)
    body_offset = (0.0, c * dy + s * dz, -s * dy + c * dz)
    return [Transform(WORLD_FRAME, BODY_FRAME, _world(y, z), roll(phi)),
            Transform(BODY_FRAME, PAYLOAD_FRAME, body_offset, roll(theta - phi))]


@dataclass
class TrailBuffer:
    """The payload's last positions for the trail (length: points kept)."""

    length: int = 90
    points: list[tuple[float, float]] = field(default_factory=list)

    def add(self, yz) -> None:
        self.points.append((float(yz[0]), float(yz[1])))
        if len(self.points) > self.length:
            del self.points[0]


class MessageTypes:
    """Where message classes come from: rclpy's (the nodes) or the rosbags typestore's (the view
    export). Both have the same field names; get(name) gives the class of 'pkg/msg/Name', and
    empty_bytes is what an empty uint8[] field takes."""

    def __init__(self, get, empty_bytes) -> None:
        self.get = get
        self.empty_bytes = empty_bytes


def _stamp(types: MessageTypes, stamp_ns: int, frame: str):
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return types.get('std_msgs/msg/Header')(stamp=types.get('builtin_interfaces/msg/Time')(sec=sec, nanosec=nanosec),
                                            frame_id=frame)


def marker_array(shapes: list[Shape], stamp_ns: int, types: MessageTypes):
    """A visualization_msgs/MarkerArray of the shapes in the world frame, stamped stamp_ns."""
    T = types.get
    Point, Color = T('geometry_msgs/msg/Point'), T('std_msgs/msg/ColorRGBA')
    markers = []
    for s in shapes:
        seconds, nanos = divmod(int(round(s.lifetime_s * 1e9)), 1_000_000_000)
        markers.append(T('visualization_msgs/msg/Marker')(
            header=_stamp(types, stamp_ns, WORLD_FRAME), ns=s.ns, id=s.id, type=s.type, action=0,
            pose=T('geometry_msgs/msg/Pose')(position=Point(x=s.position[0], y=s.position[1], z=s.position[2]),
                                             orientation=T('geometry_msgs/msg/Quaternion')(
                                                 x=s.orientation[0], y=s.orientation[1], z=s.orientation[2],
                                                 w=s.orientation[3])),
            scale=T('geometry_msgs/msg/Vector3')(x=s.scale[0], y=s.scale[1], z=s.scale[2]),
            color=Color(r=s.color[0], g=s.color[1], b=s.color[2], a=s.color[3]),
            lifetime=T('builtin_interfaces/msg/Duration')(sec=seconds, nanosec=nanos), frame_locked=s.frame_locked,
            points=[Point(x=p[0], y=p[1], z=p[2]) for p in s.points],
            colors=[Color(r=c[0], g=c[1], b=c[2], a=c[3]) for c in s.colors],
            texture_resource='', texture=T('sensor_msgs/msg/CompressedImage')(
                header=_stamp(types, 0, ''), format='', data=types.empty_bytes()),
            uv_coordinates=[], text=s.text, mesh_resource='',
            mesh_file=T('visualization_msgs/msg/MeshFile')(filename='', data=types.empty_bytes()),
            mesh_use_embedded_materials=False))
    return T('visualization_msgs/msg/MarkerArray')(markers=markers)


def tf_message(frames: list[Transform], stamp_ns: int, types: MessageTypes):
    """A tf2_msgs/TFMessage of the transforms, stamped stamp_ns."""
    T = types.get
    out = []
    for f in frames:
        out.append(T('geometry_msgs/msg/TransformStamped')(
            header=_stamp(types, stamp_ns, f.parent), child_frame_id=f.child,
            transform=T('geometry_msgs/msg/Transform')(
                translation=T('geometry_msgs/msg/Vector3')(x=f.translation[0], y=f.translation[1], z=f.translation[2]),
                rotation=T('geometry_msgs/msg/Quaternion')(x=f.rotation[0], y=f.rotation[1], z=f.rotation[2],
                                                           w=f.rotation[3]))))
    return T('tf2_msgs/msg/TFMessage')(transforms=out)
