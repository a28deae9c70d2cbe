"""Camera coverage (ray casting on the grid) and the next-best viewpoint search, on
hand-made grids."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.navigation import (
    CameraCoverage,
    CameraView,
    CostMap,
    CoverageSearch,
    OccupancyGrid,
    floor_targets,
    object_cells,
    visible_cells,
)
from taskprio.perception import camera_info_from_params
from taskprio.robots.params import TURTLEBOT

VIEW = CameraView(offset=(0.12, 0.0), heading=0.0, half_fov=math.radians(27.0),
                  min_range=0.15, max_range=2.5, target_half_width=0.05)


def _grid(walls: list[tuple[tuple[float, float], tuple[float, float]]],
          size: float = 5.0) -> OccupancyGrid:
    """All known free, with walls (axis-aligned segments, one cell thick) occupied, and a
    ring of occupied cells at the border."""
    g = OccupancyGrid((0.0, 0.0), (size, size))
    g.log_odds[:] = -g.clamp
    g.log_odds[[0, -1], :] = g.clamp
    g.log_odds[:, [0, -1]] = g.clamp
    for (x0, y0), (x1, y1) in walls:
        n = int(max(abs(x1 - x0), abs(y1 - y0)) / 0.01) + 1
        pts = np.column_stack([np.linspace(x0, x1, n), np.linspace(y0, y1, n)])
        c = g.world_to_cell(pts)
        g.log_odds[c[:, 0], c[:, 1]] = g.clamp
    return g


#: A wall at x = 2 (y = 1 to 4, gaps at both ends) with a pocket east of it (walls at
#: y = 1.8 and 2.7 from x = 2 to 2.8), open to the east.
POCKET_WALLS = [((2.0, 1.0), (2.0, 4.0)), ((2.0, 1.8), (2.8, 1.8)), ((2.0, 2.7), (2.8, 2.7))]


def _cells(g: OccupancyGrid, xy: tuple[float, float]) -> int:
    c = g.world_to_cell(np.array(xy))[0]
    return int(c[0] * g.shape[1] + c[1])


def _blocking(g: OccupancyGrid) -> np.ndarray:
    return g.occupied() | g.unknown()


def test_visible_cells_is_the_field_of_view_within_range():
    g = _grid([])
    seen = set(visible_cells(_blocking(g), g.origin, g.resolution, np.array([2.5, 2.5]), 0.0,
                             math.radians(27.0), 0.15, 2.0).tolist())
    assert _cells(g, (4.0, 2.5)) in seen  # ahead, 1.5 m
    assert _cells(g, (3.5, 2.5 + math.tan(math.radians(20)))) in seen  # 20 deg off axis
    assert _cells(g, (3.5, 2.5 + math.tan(math.radians(35)))) not in seen  # outside the FOV
    assert _cells(g, (1.5, 2.5)) not in seen  # behind
    assert _cells(g, (2.55, 2.5)) not in seen  # nearer than min_range
    assert _cells(g, (4.7, 2.5)) not in seen  # beyond max_range
    # All round: behind is seen too.
    around = visible_cells(_blocking(g), g.origin, g.resolution, np.array([2.5, 2.5]), 0.0,
                           math.pi, 0.0, 2.0)
    assert _cells(g, (1.5, 2.5)) in set(around.tolist())


def test_target_width_narrows_the_view_near_the_camera():
    g = _grid([])
    # 25 deg off axis at 0.5 m: the 5 cm half width subtends 5.7 deg, past the 27 deg edge.
    xy = (2.5 + 0.5 * math.cos(math.radians(25)), 2.5 + 0.5 * math.sin(math.radians(25)))
    args = (_blocking(g), g.origin, g.resolution, np.array([2.5, 2.5]), 0.0,
            math.radians(27.0), 0.15, 2.0)
    assert _cells(g, xy) in set(visible_cells(*args).tolist())
    assert _cells(g, xy) not in set(visible_cells(*args, target_half_width=0.05).tolist())


def test_a_surface_cell_is_seen_where_a_ray_ends_on_it_with_a_face_to_spare():
    # A wall across the view at x = 3.5: its cells block; as surfaces they are seen where
    # a ray ends on them, not behind, and at the edge of the field of view only with twice
    # the target's half width to spare (the face's centre may lie that far off).
    g = _grid([((3.5, 1.0), (3.5, 4.0))])
    surfaces = g.occupied()
    surfaces[[0, -1], :] = False
    surfaces[:, [0, -1]] = False
    args = (_blocking(g), g.origin, g.resolution, np.array([2.5, 2.5]), 0.0,
            math.radians(27.0), 0.15, 2.0, 0.05)
    plain = set(visible_cells(*args).tolist())
    hits = set(visible_cells(*args, surfaces=surfaces).tolist())
    ahead = _cells(g, (3.52, 2.5))
    assert ahead not in plain and ahead in hits
    assert _cells(g, (3.7, 2.5)) not in hits  # behind the wall
    assert plain <= hits
    edge = _cells(g, (3.52, 2.5 + 1.02 * math.tan(math.radians(23.0))))
    inner = _cells(g, (3.52, 2.5 + 1.02 * math.tan(math.radians(20.0))))
    assert inner in hits and edge not in hits
    assert _cells(g, (3.4, 2.5 + 0.9 * math.tan(math.radians(23.0)))) in plain  # the floor


def test_pocket_behind_a_wall_is_unseen_until_a_viewpoint_looks_in():
    g = _grid(POCKET_WALLS)
    cov = CameraCoverage.for_grid(VIEW, g)
    pocket = (2.4, 2.25)
    # West of the wall, looking east at it and along it: the pocket stays unseen.
    for pose in [(1.0, 2.25, 0.0), (1.0, 1.0, 0.5), (1.2, 3.5, -0.5), (0.8, 2.25, 0.2)]:
        cov.observe(pose, _blocking(g))
    assert not cov.seen.reshape(-1)[_cells(g, pocket)]
    assert cov.seen.reshape(-1)[_cells(g, (1.8, 2.25))]  # in front of the wall: seen
    # East of the pocket, looking in (west).
    new = cov.observe((3.8, 2.25, math.pi), _blocking(g))
    assert new > 0
    assert cov.seen.reshape(-1)[_cells(g, pocket)]
    # Looking away from it sees nothing of it.
    other = CameraCoverage.for_grid(VIEW, g)
    other.observe((3.8, 2.25, 0.0), _blocking(g))
    assert not other.seen.reshape(-1)[_cells(g, pocket)]


def test_unknown_cells_block_the_view_and_recompute_uses_the_newer_map():
    g = _grid([])
    g.log_odds[38:42, :] = 0.0  # an unknown band across the room at x = 1.9..2.1
    cov = CameraCoverage.for_grid(VIEW, g)
    cov.observe((1.0, 2.5, 0.0), _blocking(g))
    behind = _cells(g, (2.6, 2.5))
    assert not cov.seen.reshape(-1)[behind]
    g.log_odds[38:42, :] = -g.clamp  # the lidar found it free
    cov.recompute(_blocking(g))
    assert cov.seen.reshape(-1)[behind]
    assert len(cov.poses) == 1


def test_camera_view_from_the_robots_camera():
    v = CameraView.from_camera_info(camera_info_from_params(), 2.5, (0.0225, 0.0975), 0.05)
    fx = camera_info_from_params().K[0, 0]
    assert v.half_fov == pytest.approx(math.atan(320 / fx))
    assert math.degrees(v.half_fov) == pytest.approx(27.1, abs=0.1)
    assert v.offset == pytest.approx((TURTLEBOT.camera_x, 0.0))
    assert v.heading == pytest.approx(0.0)
    # The marker band fits in the image from a little way in front of the camera.
    assert 0.05 < v.min_range < 0.3
    assert v.max_range == 2.5
    pose = v.camera_pose((1.0, 2.0, math.pi / 2))
    assert pose == pytest.approx([1.0, 2.0 + TURTLEBOT.camera_x, math.pi / 2])


def test_bad_views_and_masks_are_refused():
    with pytest.raises(ValueError, match="half_fov"):
        CameraView((0, 0), 0.0, 0.0, 0.1, 2.0)
    with pytest.raises(ValueError, match="min_range"):
        CameraView((0, 0), 0.0, 0.5, 3.0, 2.0)
    with pytest.raises(ValueError, match="max_range"):
        CameraView.from_camera_info(camera_info_from_params(), math.nan)
    with pytest.raises(ValueError, match="never wholly in"):
        CameraView.from_camera_info(camera_info_from_params(), 2.0, (0.0, 1.0))
    g = _grid([])
    cov = CameraCoverage.for_grid(VIEW, g)
    with pytest.raises(ValueError, match="shape"):
        cov.observe((1.0, 1.0, 0.0), np.zeros((3, 3), bool))
    with pytest.raises(ValueError, match="base pose"):
        cov.observe((1.0, math.nan, 0.0), _blocking(g))


def _sweep(cov: CameraCoverage, g: OccupancyGrid, vp) -> None:
    """Images every 0.3 rad over the viewpoint's sweep (as the watcher takes them)."""
    n = max(1, math.ceil(vp.sweep / 0.3))
    for k in range(n + 1):
        cov.observe((vp.xy[0], vp.xy[1], vp.heading + vp.sweep * k / n), _blocking(g))


def _search(g: OccupancyGrid, poses, **kwargs) -> tuple[CoverageSearch, CostMap]:
    cov = CameraCoverage.for_grid(VIEW, g)
    for p in poses:
        cov.observe(p, _blocking(g))
    cm = CostMap(g, TURTLEBOT.body_radius, safety_margin=0.1)
    search = CoverageSearch(cov, turn_radius=0.25, **kwargs)
    search.prepare(g, cm, np.array(poses[-1][:2]))
    return search, cm


def test_search_finds_the_viewpoint_into_the_pocket_and_then_ends():
    g = _grid(POCKET_WALLS)
    # Seen already: west of the wall all round; east of it only looking east (away from
    # the pocket's opening).
    west = [(1.0, y, a) for y in (1.0, 2.25, 3.5) for a in np.arange(0.0, 2 * math.pi, 0.4)]
    east = [(x, y, a) for x in (3.4, 4.3) for y in (1.0, 2.25, 3.5) for a in (-1.0, 0.0, 1.0)]
    search, cm = _search(g, east + west)
    assert search.fraction() < 0.97
    pocket = g.world_to_cell(np.array([2.4, 2.25]))[0]
    assert search.unseen()[pocket[0], pocket[1]]
    vp = search.next_viewpoint(cm, np.array([1.0, 2.25]))
    assert vp is not None and vp.gain >= 4
    assert vp.xy[0] > 2.0  # east of the wall: all that is unseen lies there
    assert cm.is_traversable(vp.xy)[0]
    visits = 0
    while vp is not None:
        _sweep(search.coverage, g, vp)
        search.visited(vp)
        visits += 1
        assert visits <= 6
        vp = search.next_viewpoint(cm, vp.xy)
    assert search.done()
    assert search.fraction() >= 0.97
    assert search.coverage.seen[pocket[0], pocket[1]]


def test_cells_no_reachable_pose_sees_do_not_count():
    # A closed cupboard (walls all round) of free cells: never viewable, coverage ends at 1.
    g = _grid([((3.0, 3.0), (4.0, 3.0)), ((4.0, 3.0), (4.0, 4.0)), ((4.0, 4.0), (3.0, 4.0)),
               ((3.0, 4.0), (3.0, 3.0))])
    poses = [(x, y, a) for x in (1.0, 2.5, 4.3) for y in (1.0, 2.5, 4.3)
             for a in np.arange(0.0, 2 * math.pi, 0.4)]
    search, cm = _search(g, poses)
    inside = g.world_to_cell(np.array([3.5, 3.5]))[0]
    assert search.targets[inside[0], inside[1]]
    assert not search.viewable[inside[0], inside[1]]
    assert search.fraction() >= 0.97
    assert search.next_viewpoint(cm, np.array([1.0, 1.0])) is None


def test_search_always_ends_when_viewpoints_are_rejected():
    g = _grid(POCKET_WALLS)
    search, cm = _search(g, [(1.0, 2.25, 0.0)])
    n = len(search.candidates)
    assert n > 0 and search.fraction() < 0.5
    steps = 0
    while (vp := search.next_viewpoint(cm, np.array([1.0, 2.25]))) is not None:
        search.reject(vp, radius=0.8)  # the planner never gets there
        steps += 1
        assert steps <= n
    assert search.done()
    # Nothing a reachable pose sees remains: only what was seen counts.
    assert search.fraction() == pytest.approx(1.0)


def test_floor_targets_keep_clear_of_walls():
    g = _grid([((2.0, 0.6), (2.0, 4.4))])
    t = floor_targets(g, 0.05)
    assert not t[g.world_to_cell(np.array([2.0, 2.0]))[0][0], 40]  # the wall
    assert not t[g.world_to_cell(np.array([2.03, 2.0]))[0][0], 40]  # against it
    assert t[g.world_to_cell(np.array([2.2, 2.0]))[0][0], 40]
    assert not floor_targets(g, 0.05)[0].any()  # the border ring
    with pytest.raises(ValueError, match="threshold"):
        CoverageSearch(CameraCoverage.for_grid(VIEW, g), threshold=0.0)


def test_a_small_pocket_is_looked_into_even_past_the_threshold():
    # A big room seen all but a pocket of about 1 % of its floor: the fraction is past
    # the threshold, yet the pocket could hide an object.
    walls = [((6.0, 5.6), (6.0, 6.4)), ((6.0, 5.6), (6.5, 5.6)), ((6.0, 6.4), (6.5, 6.4))]
    g = _grid(walls, size=10.0)
    poses = [(x, y, a) for x in (1.5, 3.5, 5.0) for y in (1.5, 3.5, 5.0, 6.5, 8.5)
             for a in np.arange(0.0, 2 * math.pi, 0.8)]
    poses += [(x, y, a) for x in (7.5, 9.0) for y in (1.5, 3.5, 8.5)
              for a in np.arange(0.0, 2 * math.pi, 0.8)]
    poses += [(x, y, a) for x in (7.5, 9.0) for y in (5.0, 6.0, 7.0) for a in (-0.8, 0.0, 0.8)]
    search, cm = _search(g, poses)
    pocket = g.world_to_cell(np.array([6.25, 6.0]))[0]
    assert search.fraction() >= 0.97
    assert search.patches()[pocket[0], pocket[1]]
    vp = search.next_viewpoint(cm, np.array([5.0, 5.0]))
    assert vp is not None
    _sweep(search.coverage, g, vp)
    search.visited(vp)
    assert search.coverage.seen[pocket[0], pocket[1]]


#: A box (10 cm square) 10 cm north of a wall along y = 2 (x = 1 to 4): the lidar maps it.
BOX_XY, BOX_HALF = np.array([2.5, 2.2]), 0.05


def _box_grid(gap_cells: int = 2) -> OccupancyGrid:
    """The wall of :data:`BOX_XY` with the box's cells occupied ``gap_cells`` cells north of
    the wall's cells (0: merged with it), the box's inside cell unknown where it has one."""
    g = _grid([((1.0, 2.0), (4.0, 2.0))])
    wall_col = g.world_to_cell(np.array([2.5, 2.0]))[0][1]
    centre = g.world_to_cell(BOX_XY)[0]
    lo = wall_col + 1 + gap_cells
    g.log_odds[centre[0] - 1:centre[0] + 2, lo:lo + 3] = g.clamp
    g.log_odds[centre[0], lo + 1] = 0.0
    return g


def _box_faces(g: OccupancyGrid, gap_cells: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre, outward normal) of the faces of the mapped box of ``_box_grid(gap_cells)``
    that do not face the wall."""
    wall_col = g.world_to_cell(np.array([2.5, 2.0]))[0][1]
    row = g.world_to_cell(BOX_XY)[0][0]
    mid = g.origin + (np.array([row, wall_col + 1 + gap_cells + 1]) + 0.5) * g.resolution
    return [(mid + (1.5 * g.resolution) * n, n) for n in
            (np.array([1.0, 0.0]), np.array([-1.0, 0.0]), np.array([0.0, 1.0]))]


def _frames(pose, face: tuple[np.ndarray, np.ndarray], g: OccupancyGrid) -> bool:
    """Whether an image at base ``pose`` frames a marker on ``face`` wholly (in range, in
    the field of view with the face's half width to spare, within 75 deg of the face's
    normal, the line of sight clear of occupied cells but the box's)."""
    cam = VIEW.camera_pose(pose)
    centre, normal = face
    d = centre - cam[:2]
    r = float(np.linalg.norm(d))
    if not VIEW.min_range <= r <= VIEW.max_range:
        return False
    bearing = abs(math.remainder(math.atan2(d[1], d[0]) - cam[2], 2 * math.pi))
    if bearing + math.atan2(BOX_HALF, r) > VIEW.half_fov:
        return False
    if float(np.dot(-d / r, normal)) < math.cos(math.radians(75.0)):
        return False
    pts = cam[:2] + np.linspace(0.0, 1.0, int(r / 0.01))[:, None] * (d - 0.03 * d / r)
    c = g.world_to_cell(pts)
    return not g.occupied()[c[:, 0], c[:, 1]].any()


def _images_missing_the_box(g: OccupancyGrid, faces: list) -> list:
    """Images from all over the room, all round, except those that would frame the box or
    end a ray on it: the floor round it is seen, the box is not."""
    cov = CameraCoverage.for_grid(VIEW, g)
    box = object_cells(g, 0.1)
    out = []
    for p in [(x, y, a) for x in np.arange(0.5, 4.6, 0.6) for y in np.arange(0.5, 4.6, 0.6)
              for a in np.arange(0.0, 2 * math.pi, 0.4) if abs(y - 2.0) > 0.35]:
        if not any(_frames(p, f, g) for f in faces) and not box.reshape(-1)[
                cov.view_from(p, _blocking(g), surfaces=box)].any():
            out.append(p)
    return out


def _box_search(g: OccupancyGrid, before: list, object_size: float) -> tuple[list, int, bool]:
    """The coverage search after the images ``before``, to its end: the images it takes,
    its number of viewpoints and whether it is done."""
    cov = CameraCoverage.for_grid(VIEW, g)
    for p in before:
        cov.observe(p, _blocking(g))
    cm = CostMap(g, TURTLEBOT.body_radius, safety_margin=0.1)
    search = CoverageSearch(cov, turn_radius=0.25, min_patch=9, object_size=object_size)
    search.prepare(g, cm, np.array([2.5, 4.0]))
    images, visits = [], 0
    vp = search.next_viewpoint(cm, np.array([2.5, 4.0]))
    while vp is not None and visits < 10:
        n = max(1, math.ceil(vp.sweep / 0.3))
        for k in range(n + 1):
            pose = (vp.xy[0], vp.xy[1], vp.heading + vp.sweep * k / n)
            images.append(pose)
            cov.observe(pose, _blocking(g))
        search.visited(vp)
        visits += 1
        vp = search.next_viewpoint(cm, vp.xy)
    return images, visits, search.done()


@pytest.mark.parametrize("gap_cells", [2, 0])
def test_a_box_mapped_next_to_a_wall_gets_viewpoints_that_frame_its_free_faces(gap_cells):
    """A lidar that sees low boxes maps one next to a wall as a blob of occupied cells,
    apart from the wall or merged with it. Images had seen the floor all round it, yet
    none framed the box (a mission I layout failed "objects never found"). Its cells are
    object cells, seen only where an image's ray ends on them: the search looks at them,
    and one of its images frames a free face of the box."""
    g = _box_grid(gap_cells)
    objects = object_cells(g, 0.1)
    centre = g.world_to_cell(BOX_XY)[0]
    box = np.zeros(g.shape, dtype=bool)
    box[centre[0] - 1:centre[0] + 2, :] = g.occupied()[centre[0] - 1:centre[0] + 2, :]
    box[:, :g.world_to_cell(np.array([2.5, 2.0]))[0][1] + 1 + gap_cells] = False
    assert objects[box].sum() >= 5  # the box's far side at least
    assert not (objects & ~box).any()  # no wall cell
    assert not object_cells(g, 0.0).any()
    faces = _box_faces(g, gap_cells)
    before = _images_missing_the_box(g, faces)
    images, visits, done = _box_search(g, before, 0.1)
    assert done and 1 <= visits <= 4
    assert any(_frames(p, f, g) for p in images for f in faces)
    # Floor targets alone (object_size 0, as before): the floor round the box is seen, the
    # search ends at once and no image frames the box.
    images, visits, done = _box_search(g, before, 0.0)
    assert not any(_frames(p, f, g) for p in images for f in faces)


def test_object_cells_leave_walls_blocks_and_broken_walls_out():
    # A thin wall with gaps (grazing lidar rays), a block mapped as its outline round
    # unknown cells and a post (a blob of an object's size: it may be one).
    g = _grid([((1.0, 1.0), (1.0, 4.0))])
    col = g.world_to_cell(np.array([1.0, 0.0]))[0][0]
    g.log_odds[col, 30:70:4] = -g.clamp  # one-cell gaps every 20 cm
    g.log_odds[col, 45:48] = -g.clamp  # and one of 15 cm
    lo, hi = g.world_to_cell(np.array([[3.0, 1.0], [4.0, 2.0]]))
    g.log_odds[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1] = g.clamp
    g.log_odds[lo[0] + 1:hi[0], lo[1] + 1:hi[1]] = 0.0
    post = g.world_to_cell(np.array([2.5, 3.5]))[0]
    g.log_odds[post[0] - 1:post[0] + 2, post[1] - 1:post[1] + 2] = g.clamp
    objects = object_cells(g, 0.1)
    assert objects[post[0] - 1:post[0] + 2, post[1] - 1:post[1] + 2].all()
    objects[post[0] - 1:post[0] + 2, post[1] - 1:post[1] + 2] = False
    assert not objects.any()
    with pytest.raises(ValueError, match="object_size"):
        CoverageSearch(CameraCoverage.for_grid(VIEW, g), object_size=-0.1)


def test_candidates_are_where_the_narrow_margin_reaches():
    # A wall at x = 2.5 with a 45 cm gap: wide enough for the base with the narrow margin,
    # not the normal one. The robot west of it, the east unseen. The normal margin's region
    # alone holds only western candidates; with the narrow margin's reach the search goes
    # east to candidates that keep the normal margin.
    g = _grid([((2.5, 0.0), (2.5, 2.25)), ((2.5, 2.75), (2.5, 4.99))])
    west = [(x, y, a) for x in (0.8, 1.6) for y in (1.0, 2.5, 4.0)
            for a in np.arange(0.0, 2 * math.pi, 0.4)]
    cov = CameraCoverage.for_grid(VIEW, g)
    for p in west:
        cov.observe(p, _blocking(g))
    normal = CostMap(g, TURTLEBOT.body_radius, safety_margin=0.10)
    narrow = CostMap(g, TURTLEBOT.body_radius, safety_margin=0.05)
    gap = np.array([2.5, 2.5])
    assert narrow.is_traversable(gap)[0] and not normal.is_traversable(gap)[0]
    robot = np.array([1.6, 2.5])
    island = CoverageSearch(cov, turn_radius=0.25)
    island.prepare(g, normal, robot)
    assert len(island.candidates) and (island.candidates[:, 0] < 2.5).all()
    search = CoverageSearch(cov, turn_radius=0.25)
    search.prepare(g, normal, robot, reach=narrow)
    assert (search.candidates[:, 0] > 2.5).any()
    assert search.viewable.sum() > island.viewable.sum()
    assert normal.is_traversable(search.candidates).all()
    vp = search.next_viewpoint(narrow, robot)
    assert vp is not None and vp.xy[0] > 2.5
    with pytest.raises(ValueError, match="cost maps"):
        search.prepare(g, normal, robot, reach=CostMap(_grid([], size=4.0), 0.177))
