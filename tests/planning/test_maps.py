"""Occupancy maps: map_server YAML/image semantics, round trips, coordinates, rasterised scenes, inflation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from PIL import Image

from solonav.planning.map_files import image_to_grid, load_map, save_map
from solonav.planning.maps import FREE, OCCUPIED, UNKNOWN, MapError, OccupancyMap, rasterize_obstacles
from solonav.planning.office import example_map_path, office_map
from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.utils.validation import ConfigError

F, O, U = FREE, OCCUPIED, UNKNOWN


def write_map(tmp_path, pixels, name="m", suffix=".pgm", mode_pil=None, **fields):
    """A hand-made map: the image (from a uint8 array) and its YAML; ``fields`` override the defaults."""
    image = f"{name}{suffix}"
    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode=mode_pil).save(tmp_path / image)
    doc = {"image": image, "resolution": 0.1, "origin": [1.0, 2.0, 0.0], "negate": 0, "occupied_thresh": 0.65,
           "free_thresh": 0.196}
    doc.update(fields)
    doc = {k: v for k, v in doc.items() if v is not None}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


# --- map_server semantics ------------------------------------------------------------------------------------
PIXELS = np.array([[0, 254, 205],
                   [128, 255, 100]], dtype=np.uint8)


def test_trinary_thresholds_and_row_order():
    # p = (255 - v) / 255: 0 -> 1.0 occupied, 254 -> 0.004 free, 205 -> 0.196 (> free_thresh 0.196) unknown,
    # 128 -> 0.498 unknown, 255 -> 0 free, 100 -> 0.608 unknown. Image row 0 is the top: the grid's last row.
    grid = image_to_grid(PIXELS, occupied_thresh=0.65, free_thresh=0.196)
    assert grid.tolist() == [[U, F, U], [O, F, U]]
    grid = image_to_grid(PIXELS, occupied_thresh=0.6, free_thresh=0.5)
    assert grid.tolist() == [[F, F, O], [O, F, F]]


def test_negate_swaps_black_and_white():
    # negate: p = v / 255: 0 free, 254 occupied, 205 -> 0.80 occupied, 128 -> 0.50 unknown, 255 occupied, 100 unknown
    grid = image_to_grid(PIXELS, negate=True, occupied_thresh=0.65, free_thresh=0.196)
    assert grid.tolist() == [[U, O, U], [F, O, O]]


def test_colour_alpha_scale_and_raw_modes():
    rgb = np.array([[[255, 0, 0], [255, 255, 255]]], dtype=np.uint8)  # shade 1/3 -> p 0.667 occupied; white free
    assert image_to_grid(rgb, occupied_thresh=0.65, free_thresh=0.196).tolist() == [[O, F]]
    rgba = np.array([[[255, 255, 255, 0], [255, 255, 255, 255]]], dtype=np.uint8)
    # trinary averages alpha in: transparent white has shade 0.75, p 0.25: unknown; scale: not opaque -> unknown
    assert image_to_grid(rgba, occupied_thresh=0.65, free_thresh=0.196).tolist() == [[U, F]]
    assert image_to_grid(rgba, mode="scale", occupied_thresh=0.65, free_thresh=0.196).tolist() == [[U, F]]
    grey = np.array([[0, 102, 153, 255]], dtype=np.uint8)  # p = 1.0, 0.6, 0.4, 0.0
    scaled = image_to_grid(grey, mode="scale", occupied_thresh=0.8, free_thresh=0.2)
    assert scaled.tolist() == [[O, round((0.6 - 0.2) / 0.6 * 100), round((0.4 - 0.2) / 0.6 * 100), F]]
    raw = image_to_grid(np.array([[0, 37, 100, 101, 255]], dtype=np.uint8), mode="raw", negate=True)
    assert raw.tolist() == [[0, 37, 100, U, U]]


def test_load_map_from_files(tmp_path):
    path = write_map(tmp_path, PIXELS)
    m = load_map(path)
    assert m.grid.tolist() == [[U, F, U], [O, F, U]]
    assert m.resolution == 0.1 and m.origin == (1.0, 2.0, 0.0)
    rgba = np.zeros((2, 2, 4), dtype=np.uint8)
    rgba[..., 3] = 255
    rgba[0, 0] = [255, 255, 255, 255]
    path = write_map(tmp_path, rgba, name="c", suffix=".png", mode="scale", negate=1)
    assert load_map(path).grid.tolist() == [[F, F], [O, F]]  # negate: black is free


@pytest.mark.parametrize("mode", ["trinary", "raw"])
def test_save_load_round_trip(tmp_path, mode):
    rng = np.random.default_rng(0)
    values = [F, O, U] if mode == "trinary" else list(range(0, 101)) + [U]
    grid = rng.choice(values, size=(7, 11))
    m = OccupancyMap(grid, 0.05, (-1.5, 2.25, 0.3))
    path = save_map(m, tmp_path / "sub" / "round.yaml", mode=mode)
    assert sorted(p.name for p in path.parent.iterdir()) == ["round.pgm", "round.yaml"]  # no temporary files left
    assert (path.parent / "round.pgm").read_bytes().startswith(b"P5")
    doc = yaml.safe_load(path.read_text())
    assert doc["image"] == "round.pgm" and doc["mode"] == mode and doc["origin"] == [-1.5, 2.25, 0.3]
    back = load_map(path)
    np.testing.assert_array_equal(back.grid, m.grid)
    assert back.resolution == m.resolution and back.origin == m.origin and back.fingerprint() == m.fingerprint()
    png = load_map(save_map(m, tmp_path / "png.yaml", image="png.png", mode=mode))
    np.testing.assert_array_equal(png.grid, m.grid)


def test_trinary_save_pixels():
    m = OccupancyMap(np.array([[0, 100, -1, 10, 90, 50]]), 1.0)
    assert m.to_image().tolist() == [[254, 0, 205, 254, 0, 205]]


@pytest.mark.parametrize(("change", "match"), [
    ({"resolution": None}, "missing field 'resolution'"),
    ({"image": None}, "missing field 'image'"),
    ({"negate": None}, "missing field 'negate'"),
    ({"resolution": -0.1}, "resolution must be > 0, got -0.1"),
    ({"resolution": "fine"}, "resolution must be a number, got 'fine'"),
    ({"origin": [0.0, 0.0]}, r"origin must be a list of 3 numbers"),
    ({"origin": [0.0, "x", 0.0]}, r"origin\[1\] must be a number, got 'x'"),
    ({"negate": 2}, "negate must be 0 or 1, got 2"),
    ({"occupied_thresh": 1.5}, r"occupied_thresh must be in \[0, 1\], got 1.5"),
    ({"free_thresh": 0.9}, r"free_thresh \(0.9\) must not exceed occupied_thresh \(0.65\)"),
    ({"mode": "fuzzy"}, "mode must be one of .*, got 'fuzzy'"),
    ({"image": "nowhere.pgm"}, "image file .*nowhere.pgm.*does not exist"),
    ({"image": 3}, "image must be a file name, got 3"),
])
def test_bad_yaml_fields_are_named(tmp_path, change, match):
    path = write_map(tmp_path, PIXELS, **change)
    with pytest.raises(MapError, match=match):
        load_map(path)


def test_malformed_files(tmp_path):
    with pytest.raises(MapError, match="does not exist"):
        load_map(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: [unclosed\n")
    with pytest.raises(MapError, match="not valid YAML"):
        load_map(bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(MapError, match="must be a mapping"):
        load_map(bad)
    path = write_map(tmp_path, PIXELS)
    (tmp_path / "m.pgm").write_bytes(b"not an image at all")
    with pytest.raises(MapError, match="could not be read"):
        load_map(path)
    assert issubclass(MapError, ConfigError)


def test_map_values_are_checked():
    with pytest.raises(MapError, match="map.resolution must be > 0"):
        OccupancyMap(np.zeros((2, 2)), 0.0)
    with pytest.raises(MapError, match="map.grid values must be -1 .* got 101"):
        OccupancyMap(np.array([[0, 101]]), 0.1)
    with pytest.raises(MapError, match="map.origin must be a list of 3"):
        OccupancyMap(np.zeros((2, 2), dtype=int), 0.1, (0.0, 0.0))
    with pytest.raises(MapError, match="must hold integers .* with non-integer values"):
        OccupancyMap(np.full((2, 2), 0.5), 0.1)
    assert OccupancyMap(np.full((2, 2), 100.0), 0.1).grid.tolist() == [[O, O], [O, O]]
    with pytest.raises(MapError, match="2-D"):
        OccupancyMap(np.zeros(3, dtype=int), 0.1)
    m = OccupancyMap(np.array([[True, False]]), 0.1)
    assert m.grid.tolist() == [[O, F]] and not m.grid.flags.writeable
    with pytest.raises(MapError, match=r"save_map.image must be a .pgm or .png"):
        save_map(m, "x.yaml", image="x.jpg")


# --- coordinates -----------------------------------------------------------------------------------------------
def test_world_cell_conversions():
    m = OccupancyMap(np.zeros((20, 30), dtype=int), 0.1, (1.0, 2.0, 0.0))
    assert m.world_to_cell([1.05, 2.05]).tolist() == [0, 0]
    assert m.world_to_cell([[1.25, 2.05], [3.99, 3.01]]).tolist() == [[0, 2], [10, 29]]
    np.testing.assert_allclose(m.cell_to_world([10, 29]), [3.95, 3.05])
    assert m.bounds == pytest.approx((1.0, 4.0, 2.0, 4.0))
    assert m.contains([[0.99, 2.5], [1.01, 2.5], [4.01, 2.5]]).tolist() == [False, True, False]
    rotated = OccupancyMap(np.zeros((20, 30), dtype=int), 0.1, (0.0, 0.0, math.pi / 2))
    # The map's x axis (columns) is the world's y axis: cell (row 0, col 3) is at local (0.35, 0.05).
    np.testing.assert_allclose(rotated.cell_to_world([0, 3]), [-0.05, 0.35], atol=1e-12)
    rng = np.random.default_rng(0)
    for mm in (m, rotated, OccupancyMap(np.zeros((20, 30), dtype=int), 0.05, (-3.0, 1.0, 0.7))):
        cells = np.stack([rng.integers(0, 20, 50), rng.integers(0, 30, 50)], axis=1)
        np.testing.assert_array_equal(mm.world_to_cell(mm.cell_to_world(cells)), cells)
        pts = mm.cell_to_world(cells) + rng.uniform(-0.49, 0.49, (50, 2)) * mm.resolution / math.sqrt(2)
        np.testing.assert_array_equal(mm.world_to_cell(pts), cells)
        np.testing.assert_allclose(mm.local_to_world(mm.world_to_local(pts)), pts, atol=1e-12)


def test_value_at_and_masks():
    m = OccupancyMap(np.array([[0, 100], [-1, 70]]), 1.0)
    assert m.value_at([[0.5, 0.5], [1.5, 0.5], [0.5, 1.5], [1.5, 1.5], [5.0, 5.0]]).tolist() == [0, 100, -1, 70, -1]
    assert m.obstacle_mask().tolist() == [[False, True], [True, True]]
    assert m.obstacle_mask(unknown_is_obstacle=False, occupied_threshold=100).tolist() == [[False, True],
                                                                                          [False, False]]
    with pytest.raises(ConfigError, match="occupied_threshold must be an integer percent in 1-100, got 0"):
        m.obstacle_mask(occupied_threshold=0)


# --- rasterising and inflating -------------------------------------------------------------------------------------
def test_rasterized_obstacles_at_known_cells():
    rect = PolygonObstacle(((1.02, 1.02), (1.98, 1.02), (1.98, 1.48), (1.02, 1.48)))
    disc = CircleObstacle((0.5, 0.5), 0.22)
    m = rasterize_obstacles(ObstacleSet((rect, disc)), (0.0, 3.0, 0.0, 2.0), 0.1)
    assert m.shape == (20, 30) and m.origin == (0.0, 0.0, 0.0)
    rows, cols = np.indices(m.shape)
    cx, cy = (cols + 0.5) * 0.1, (rows + 0.5) * 0.1
    expected_rect = (cols >= 10) & (cols <= 19) & (rows >= 10) & (rows <= 14)  # centres 1.05-1.95, 1.05-1.45
    expected_disc = np.hypot(cx - 0.5, cy - 0.5) <= 0.22 + 0.05  # within half a cell of the disc
    np.testing.assert_array_equal(m.grid == OCCUPIED, expected_rect | expected_disc)
    assert set(np.unique(m.grid)) == {FREE, OCCUPIED}
    assert rasterize_obstacles(ObstacleSet(), (0, 1, 0, 1), 0.25).grid.tolist() == [[0] * 4] * 4


def test_rasterized_room_scene():
    from solonav.sim.scenes import room

    scene = room(3)
    m = rasterize_obstacles(scene.obstacles, scene.bounds, 0.05)
    values = m.value_at(np.array([scene.robot_start, scene.robot_goal, [0.0, 5.1], [-5.1, 0.0]]))
    assert values.tolist() == [FREE, FREE, OCCUPIED, OCCUPIED]  # the ends free, the walls (5.0-5.2 m) occupied
    centres = m.cell_to_world(np.stack(np.indices(m.shape), axis=-1).reshape(-1, 2))
    d = scene.obstacles.distance_to_points(centres)
    occupied = m.grid.reshape(-1) == OCCUPIED
    assert np.all(d[occupied] <= 0.025 + 1e-9) and np.all(d[~occupied] > 0.025)


def test_distance_field_and_inflation():
    grid = np.zeros((11, 11), dtype=int)
    grid[5, 5] = OCCUPIED
    m = OccupancyMap(grid, 0.1)
    rows, cols = np.indices(grid.shape)
    centre_dist = np.hypot(rows - 5, cols - 5) * 0.1
    np.testing.assert_allclose(m.distance_field(), np.where(centre_dist > 0, centre_dist - 0.05, 0.0))
    inflated = m.inflate(0.25)
    np.testing.assert_array_equal(inflated.grid == OCCUPIED, centre_dist - 0.05 < 0.25 - 1e-12)
    assert np.count_nonzero(inflated.grid == OCCUPIED) == 25  # centres closer than 3 cells
    assert inflated is not m and np.count_nonzero(m.grid) == 1
    bordered = OccupancyMap(np.zeros((3, 3), dtype=int), 1.0).distance_field(border_is_obstacle=True)
    np.testing.assert_allclose(bordered, [[0.5, 0.5, 0.5], [0.5, 1.5, 0.5], [0.5, 0.5, 0.5]])
    assert np.all(np.isinf(OccupancyMap(np.zeros((3, 3), dtype=int), 1.0).distance_field()))
    with pytest.raises(ConfigError, match="inflate.radius must be >= 0, got -1"):
        m.inflate(-1)


def test_shipped_office_map_is_the_generated_one():
    shipped = load_map(example_map_path("office"))
    generated = office_map()
    np.testing.assert_array_equal(shipped.grid, generated.grid)
    assert shipped.resolution == 0.05 and shipped.origin == generated.origin
    assert 200 <= shipped.width <= 600 and 200 <= shipped.height <= 600
    counts = {v: int(np.count_nonzero(shipped.grid == v)) for v in (FREE, OCCUPIED, UNKNOWN)}
    assert all(c > 1000 for c in counts.values())
    with pytest.raises(ConfigError, match="example map name must be one of .*office.*, got 'castle'"):
        example_map_path("castle")
