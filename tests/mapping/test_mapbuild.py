"""The separated map building: few merges, a map good enough to localise in."""

import numpy as np

from freewalk.geometry.se2 import se2_compose, se2_inverse
from freewalk.logs.rooms import load_room
from freewalk.mapping.line_merge import distance_to_segments
from freewalk.mapping.localize import localize_scans
from freewalk.mapping.mapbuild import MapBuildConfig, build_map_separated, merge_schedule
from freewalk.sim.carrier import simulate_walk


def test_merge_schedule_is_even() -> None:
    assert merge_schedule(119, 10) == {0, 13, 26, 39, 52, 66, 79, 92, 105, 118}
    assert merge_schedule(3, 10) == {0, 1, 2}
    assert merge_schedule(0, 10) == set()


def test_map_of_the_hive_lies_on_its_walls_and_localises() -> None:
    plan = load_room("hive")
    log = simulate_walk(plan, "loop", 10.0, seed=6)
    assert log.ground_truth is not None
    line_map, _traj = build_map_separated(log.scans, MapBuildConfig(n_merged=5))
    assert line_map.provenance["builder"] == "separated"
    assert 5 <= int(line_map.provenance["merged"]) <= 8  # type: ignore[call-overload]
    T_world_map = log.ground_truth.poses[0]
    ends = se2_compose(
        T_world_map,
        np.column_stack([line_map.segments.reshape(-1, 2), np.zeros(2 * len(line_map))]),
    )
    assert np.percentile(distance_to_segments(ends[:, :2], plan.segments), 95) < 0.03
    walk = simulate_walk(plan, "random", 10.0, seed=7)
    assert walk.ground_truth is not None
    gt = se2_compose(se2_inverse(T_world_map), walk.ground_truth.poses)
    est, results = localize_scans(line_map, walk.scans, gt[0])
    err = np.hypot(*(est.positions_xy - gt[:, :2]).T)
    assert all(r.ok for r in results) and np.sqrt(np.mean(err**2)) < 0.02
