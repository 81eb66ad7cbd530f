"""MAV sensors against hand-computed footprints and a brute-force ray-box oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gridmap.elevated import NO_SURFACE, SURFACE, ElevatedMap
from protocol.grid import GridGeometry
from sims.elevated_world import SurfaceField
from sims.errors import SensorError
from sims.mav_sensors import DepthSensor, DepthSensorConfig, Sonar, SonarConfig, traverse

RES = 0.1


def field_of(top: np.ndarray) -> SurfaceField:
    """A SurfaceField of ``top[iy, ix]`` at 0.1 m from the origin."""
    height, width = top.shape
    geo = GridGeometry(width=width, height=height, resolution_m=RES)
    return SurfaceField(geometry=geo, top_m=np.asarray(top, dtype=np.float64))


def disc(radius_cells: float, width: int, centre: tuple[int, int]) -> set[int]:
    """Flat indices of cells whose centre is within ``radius_cells`` of the centre cell's."""
    cx, cy = centre
    return {
        (cy + dy) * width + cx + dx
        for dy in range(-5, 6)
        for dx in range(-5, 6)
        if dx * dx + dy * dy <= radius_cells**2 + 1e-9
    }


def test_floor_footprint_is_the_hand_computed_disc() -> None:
    """90° cone, 0.3 m up over bare floor: the 29 cells within 3 cells of the centre."""
    f = field_of(np.zeros((11, 11)))
    obs = DepthSensor(DepthSensorConfig(fov_rad=math.pi / 2)).observe(f, 0.55, 0.55, 0.3)
    assert set(obs.indices.tolist()) == disc(3, 11, (5, 5))
    assert len(obs.indices) == 29
    assert bool(np.all(obs.states == NO_SURFACE)) and not obs.heights_m.any()


def test_footprint_shrinks_on_a_raised_surface() -> None:
    """A 0.1 m surface everywhere, 0.3 m up: the footprint on it has radius 2 cells (13)."""
    f = field_of(np.full((11, 11), 0.1))
    obs = DepthSensor(DepthSensorConfig(fov_rad=math.pi / 2)).observe(f, 0.55, 0.55, 0.3)
    assert set(obs.indices.tolist()) == disc(2, 11, (5, 5))
    assert bool(np.all(obs.states == SURFACE))
    assert obs.heights_m == pytest.approx(np.full(13, 0.1))


def test_a_wall_hides_what_lies_behind_it() -> None:
    """A wall column at ix=7: its cells in the footprint are reported, ix=8 is not."""
    top = np.zeros((11, 11))
    top[:, 7] = np.inf
    f = field_of(top)
    obs = DepthSensor(DepthSensorConfig(fov_rad=math.pi / 2)).observe(f, 0.55, 0.55, 0.3)
    expected = {i for i in disc(3, 11, (5, 5)) if i % 11 <= 7}
    assert set(obs.indices.tolist()) == expected
    assert bool(np.all(obs.states == NO_SURFACE))


def test_slant_range_limits_the_footprint() -> None:
    """Range 0.5 m at 0.4 m up: horizontal reach sqrt(0.25 - 0.16) = 0.3 m (3 cells)."""
    f = field_of(np.zeros((11, 11)))
    sensor = DepthSensor(DepthSensorConfig(fov_rad=math.radians(120), range_m=0.5))
    obs = sensor.observe(f, 0.55, 0.55, 0.4)
    assert set(obs.indices.tolist()) == disc(3, 11, (5, 5))
    assert sensor.footprint_radius_m(0.4) == pytest.approx(0.3)


def test_unknown_cells_are_never_reported() -> None:
    """NaN (outside the building) cells are neither reported nor seen through."""
    top = np.zeros((11, 11))
    top[5, 6] = np.nan
    obs = DepthSensor(DepthSensorConfig(fov_rad=math.pi / 2)).observe(
        field_of(top), 0.55, 0.55, 0.3
    )
    reported = set(obs.indices.tolist())
    assert 5 * 11 + 6 not in reported and 5 * 11 + 7 not in reported  # behind it, in line
    assert 5 * 11 + 4 in reported


def oracle_interval(
    start: tuple[float, float], end: tuple[float, float], cell: tuple[int, int]
) -> tuple[float, float] | None:
    """Liang-Barsky: the part [t0, t1] (fractions of the segment) inside cell (kx, ky)."""
    (gx, gy), (ex, ey), (kx, ky) = start, end, cell
    t0, t1 = 0.0, 1.0
    for p, q in (
        (-(ex - gx), gx - kx),
        (ex - gx, kx + 1 - gx),
        (-(ey - gy), gy - ky),
        (ey - gy, ky + 1 - gy),
    ):
        if p == 0:
            if q < 0:
                return None
            continue
        r = q / p
        if p < 0:
            t0 = max(t0, r)
        else:
            t1 = min(t1, r)
    return (t0, t1) if t1 > t0 else None


def oracle_depth(
    top: np.ndarray, xyz: tuple[float, float, float], *, tan_a: float, range_m: float
) -> dict[int, float]:
    """Brute force: every cell in the cone, seen if no other box rises above the view."""
    x, y, z = xyz
    height, width = top.shape
    gx, gy = x / RES, y / RES
    seen: dict[int, float] = {}
    for cy in range(height):
        for cx in range(width):
            t = top[cy, cx]
            if np.isnan(t):
                continue
            h = 0.0 if np.isinf(t) else t
            r = math.hypot((cx + 0.5 - gx) * RES, (cy + 0.5 - gy) * RES)
            if not (h < z and r <= (z - h) * tan_a + 1e-12 and math.hypot(r, z - h) <= range_m):
                continue
            length = math.hypot(cx + 0.5 - gx, cy + 0.5 - gy)
            blocked = False
            for ky in range(height):
                for kx in range(width):
                    if (kx, ky) == (cx, cy):
                        continue
                    part = oracle_interval((gx, gy), (cx + 0.5, cy + 0.5), (kx, ky))
                    if part is None or (part[1] - part[0]) * length <= 1e-9:
                        continue
                    if not top[ky, kx] < z - (z - h) * part[1]:
                        blocked = True
            if not blocked:
                seen[cy * width + cx] = t
    return seen


@pytest.mark.parametrize("seed", range(12))
def test_depth_sensor_matches_the_brute_force_oracle(seed: int) -> None:
    """Random 2.5-D scenes: the same cells, states and heights as the ray-box oracle."""
    rng = np.random.default_rng(seed)
    top = rng.choice([0.0, 0.0, 0.0, 0.4, 0.7, np.inf, np.nan], size=(12, 12))
    x, y = rng.uniform(0.3, 0.9, size=2)
    top[int(y / RES), int(x / RES)] = 0.0
    z = float(rng.uniform(0.8, 1.2))
    fov = float(rng.uniform(math.radians(30), math.radians(70)))
    config = DepthSensorConfig(fov_rad=fov, range_m=1.3)
    obs = DepthSensor(config).observe(field_of(top), float(x), float(y), z)
    expected = oracle_depth(top, (float(x), float(y), z), tan_a=math.tan(fov / 2), range_m=1.3)
    assert obs.indices.tolist() == sorted(expected)
    for i, state, h in zip(obs.indices, obs.states, obs.heights_m, strict=True):
        t = expected[int(i)]
        if np.isfinite(t) and t > 0:
            assert state == SURFACE and h == pytest.approx(t)
        else:
            assert state == NO_SURFACE and h == 0


def test_traverse_visits_the_cells_a_segment_crosses_in_order() -> None:
    """traverse gives exactly the oracle's cells with positive length, sorted by entry."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        gx, gy = rng.uniform(2, 8, size=2)
        angle = rng.uniform(-math.pi, math.pi)
        length = float(rng.uniform(0.5, 6))
        walk = traverse(
            gx, gy, np.array([math.cos(angle)]), np.array([math.sin(angle)]), np.array([length])
        )
        got = [
            (int(a), int(b))
            for a, b, v in zip(walk.ix[0], walk.iy[0], walk.valid[0], strict=True)
            if v
        ]
        ex, ey = gx + length * math.cos(angle), gy + length * math.sin(angle)
        parts = []
        for ky in range(-8, 20):
            for kx in range(-8, 20):
                part = oracle_interval((gx, gy), (ex, ey), (kx, ky))
                if part is not None and (part[1] - part[0]) * length > 1e-9:
                    parts.append((part[0], (kx, ky)))
        assert got == [cell for _, cell in sorted(parts)]


def corridor(desk_ix: int = 10, wall_ix: int | None = None) -> SurfaceField:
    """A 20 x 3 corridor, walls all round, a 0.7 m desk at (desk_ix, 1)."""
    top = np.zeros((3, 20))
    top[0, :] = top[-1, :] = np.inf
    top[:, 0] = top[:, -1] = np.inf
    top[1, desk_ix] = 0.7
    if wall_ix is not None:
        top[1, wall_ix] = np.inf
    return field_of(top)


def sonar(beam_deg: float = 90.0, range_m: float = 4.0) -> Sonar:
    """Four rays (W, S, E, N) with the given beam half-angle."""
    return Sonar(
        SonarConfig(
            range_m=range_m,
            angular_resolution_rad=math.pi / 2,
            beam_half_angle_rad=math.radians(beam_deg),
        )
    )


def test_sonar_detects_a_desk_down_the_corridor() -> None:
    """The east ray detects the desk cell (10, 1); nothing else is detected."""
    obs = sonar().scan(corridor(), 0.15, 0.15, 0.0, 1.0)
    assert obs.detected.tolist() == [1 * 20 + 10]
    assert obs.indices.size == 0


def test_sonar_beam_must_reach_down_to_the_surface() -> None:
    """1.0 m up, desk top 0.7 m, leaving its cell 0.95 m away: tan b >= 0.3 / 0.95, so a 15°
    beam misses it and a 20° beam finds it (hand-computed: b >= 17.5°)."""
    assert sonar(beam_deg=15.0).scan(corridor(), 0.15, 0.15, 0.0, 1.0).detected.size == 0
    assert sonar(beam_deg=20.0).scan(corridor(), 0.15, 0.15, 0.0, 1.0).detected.tolist() == [30]


def test_sonar_is_stopped_by_walls_and_range() -> None:
    """A wall before the desk, or a range short of it, detects nothing."""
    assert sonar().scan(corridor(wall_ix=5), 0.15, 0.15, 0.0, 1.0).detected.size == 0
    assert sonar(range_m=0.8).scan(corridor(), 0.15, 0.15, 0.0, 1.0).detected.size == 0
    assert sonar(range_m=0.86).scan(corridor(), 0.15, 0.15, 0.0, 1.0).detected.tolist() == [30]


def oracle_sonar(
    top: np.ndarray,
    xyz: tuple[float, float, float],
    angles: np.ndarray,
    *,
    tan_b: float,
    range_m: float,
) -> set[int]:
    """Brute force: each ray's boxes in order of entry; the first wall or beam-reached surface."""
    x, y, z = xyz
    height, width = top.shape
    gx, gy = x / RES, y / RES
    start = (math.floor(gx), math.floor(gy))
    length = range_m / RES
    found: set[int] = set()
    for angle in angles:
        ex, ey = gx + length * math.cos(angle), gy + length * math.sin(angle)
        parts = []
        for ky in range(height):
            for kx in range(width):
                part = oracle_interval((gx, gy), (ex, ey), (kx, ky))
                if part is not None and (part[1] - part[0]) * length > 1e-9 and (kx, ky) != start:
                    parts.append((part[0], part[1], kx, ky))
        for _, t1, kx, ky in sorted(parts):
            t = top[ky, kx]
            if not np.isfinite(t):
                break
            if t > 0 and t >= z - t1 * length * RES * tan_b:
                found.add(ky * width + kx)
                break
    return found


@pytest.mark.parametrize("seed", range(10))
def test_sonar_matches_the_brute_force_oracle(seed: int) -> None:
    """Random scenes and beams: the same detected cells as the ray-box oracle."""
    rng = np.random.default_rng(100 + seed)
    top = rng.choice([0.0] * 8 + [0.4, 0.7, np.inf, np.nan], size=(14, 14))
    x, y = rng.uniform(0.4, 1.0, size=2)
    top[int(y / RES), int(x / RES)] = 0.0
    z = float(rng.uniform(0.8, 1.2))
    beam = float(rng.choice([math.radians(10), math.radians(30), math.pi / 2]))
    config = SonarConfig(
        range_m=0.9, angular_resolution_rad=math.radians(7), beam_half_angle_rad=beam
    )
    yaw = float(rng.uniform(-math.pi, math.pi))
    obs = Sonar(config).scan(field_of(top), float(x), float(y), yaw, z)
    angles = yaw + config.ray_offsets_rad()
    expected = oracle_sonar(top, (float(x), float(y), z), angles, tan_b=math.tan(beam), range_m=0.9)
    assert set(obs.detected.tolist()) == expected


def test_a_reading_becomes_an_elevated_map_update() -> None:
    """Depth and sonar observations joined into an ElevatedMap: mapped and detected cells."""
    f = corridor()
    emap = ElevatedMap(f.geometry)
    emap.apply(sonar().scan(f, 0.15, 0.15, 0.0, 1.0))
    assert emap.detected_unmapped.reshape(-1).nonzero()[0].tolist() == [30]
    emap.apply(DepthSensor().observe(f, 1.05, 0.15, 1.0))
    assert emap.states[1, 10] == SURFACE and emap.heights_m[1, 10] == pytest.approx(0.7)
    assert not emap.detected_unmapped.any()


@pytest.mark.parametrize(
    ("pose", "match"),
    [
        ((float("nan"), 0.15, 1.0), "finite"),
        ((5.0, 0.15, 1.0), "off the map"),
        ((0.05, 0.05, 1.0), "not above its cell"),  # inside the wall
        ((1.05, 0.15, 0.5), "not above its cell"),  # below the desk top
    ],
)
def test_bad_poses_are_rejected(pose: tuple[float, float, float], match: str) -> None:
    """Non-finite, off-grid, in-wall or under-surface poses raise SensorError."""
    with pytest.raises(SensorError, match=match):
        DepthSensor().observe(corridor(), *pose)
    with pytest.raises(SensorError, match=match):
        sonar().scan(corridor(), pose[0], pose[1], 0.0, pose[2])


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: DepthSensorConfig(fov_rad=math.pi), "fov_rad"),
        (lambda: DepthSensorConfig(range_m=0.0), "range_m"),
        (lambda: SonarConfig(beam_half_angle_rad=2.0), "beam_half_angle_rad"),
        (lambda: SonarConfig(angular_resolution_rad=0.0), "angular_resolution_rad"),
    ],
)
def test_bad_sensor_configs_are_rejected(make: object, match: str) -> None:
    """Out-of-range sensor parameters raise SensorError naming the field."""
    with pytest.raises(SensorError, match=match):
        make()  # type: ignore[operator]
