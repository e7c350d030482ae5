"""The marker geometry and the transforms against the model: the payload where the model puts it, the
body rolled by phi, the transforms composing to the markers."""

import json
import math

import numpy as np
import pytest

from uav_payload_core import visual
from uav_payload_core.contract import RECORDED_TOPICS
from uav_payload_core.model import payload_position

from ..conftest import REPO

STATES = [
    [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1.5, 0.3, 2.0, -0.1, 0.4, 0.2, -0.2, 0.1],
    [-2.0, 0.0, 0.5, 0.0, -1.2, 0.0, 0.7, 0.0],
]


def rotate(q, v):
    """v rotated by the unit quaternion q = (x, y, z, w)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def by_ns(shapes):
    return {(s.ns, s.id): s for s in shapes}


@pytest.mark.parametrize('x', STATES)
def test_the_payload_marker_is_where_the_model_puts_it_and_the_body_rolls_by_phi(params, x):
    shapes = by_ns(visual.vehicle(x, params))
    py, pz = payload_position(x, params)
    assert shapes['payload', 0].position == pytest.approx((0.0, py, pz), abs=1e-15)
    assert math.hypot(py - x[0], pz - x[2]) == pytest.approx(params.l)
    body = shapes['uav', 0]
    assert body.position == (0.0, x[0], x[2])
    # the body's y axis (its arms) turned by phi about the world x axis
    arm = rotate(body.orientation, [0.0, 1.0, 0.0])
    np.testing.assert_allclose(arm, [0.0, math.cos(x[6]), math.sin(x[6])], atol=1e-15)
    tips = np.array(shapes['uav', 1].points)
    np.testing.assert_allclose(tips[1] - tips[0], 2 * visual.ARM_HALF_SPAN_M * arm, atol=1e-15)
    np.testing.assert_allclose(shapes['link', 0].points, [(0.0, x[0], x[2]), (0.0, py, pz)], atol=1e-15)
    assert all(s.frame_locked and s.lifetime_s > 0 for s in shapes.values())


@pytest.mark.parametrize('x', STATES)
def test_the_transforms_compose_to_the_markers(params, x):
    body, payload = visual.transforms(x, params)
    assert (body.parent, body.child, payload.parent, payload.child) == ('world', 'uav_body', 'uav_body', 'payload')
    origin = np.array(body.translation) + rotate(body.rotation, payload.translation)
    shapes = by_ns(visual.vehicle(x, params))
    np.testing.assert_allclose(origin, shapes['payload', 0].position, atol=1e-14)
    # the payload frame is turned by theta in the world: its -z axis runs along the link, away from the UAV
    q_world = np.array(visual.roll(x[4]))
    combined = rotate(body.rotation, rotate(payload.rotation, [0.0, 0.0, -1.0]))
    np.testing.assert_allclose(combined, rotate(q_world, [0.0, 0.0, -1.0]), atol=1e-14)
    np.testing.assert_allclose(combined, [0.0, math.sin(x[4]), -math.cos(x[4])], atol=1e-14)


def test_the_trail_fades_towards_its_oldest_point():
    buffer = visual.TrailBuffer(length=5)
    for k in range(8):
        buffer.add((0.1 * k, 1.0))
    trail = visual.trail(buffer.points)
    assert len(trail.points) == 5 and trail.points[0] == pytest.approx((0.0, 0.3, 1.0))
    alphas = [c[3] for c in trail.colors]
    assert alphas == sorted(alphas) and alphas[-1] == pytest.approx(0.8)


def test_the_foxglove_layout_shows_the_suites_topics():
    layout = json.loads((REPO / 'config' / 'foxglove_layout.json').read_text())
    panels = layout['configById']
    assert any(k.startswith('3D!') for k in panels) and any(k.startswith('DiagnosticSummary!') for k in panels)
    topics = {t.name if t.name.startswith('/') else '/' + t.name for t in RECORDED_TOPICS}
    used = [p['value'].split('.')[0] for k, v in panels.items() if k.startswith('Plot!') for p in v['paths']]
    assert set(used) <= topics and {'/uav_payload/state', '/uav_payload/command', '/uav_payload/reference'} <= set(used)
    three_d = next(v for k, v in panels.items() if k.startswith('3D!'))
    assert set(three_d['topics']) <= topics

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])
    assert sorted(leaves(layout['layout'])) == sorted(panels)
