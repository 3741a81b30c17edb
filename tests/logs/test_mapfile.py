"""The map file round-trips and rejects corrupt files with a clear message."""

from pathlib import Path

import numpy as np
import pytest

from freewalk.errors import MapError
from freewalk.logs.mapfile import map_to_json, read_map, write_map
from freewalk.mapping.linemap import LineMap


def _map() -> LineMap:
    rng = np.random.default_rng(0)
    return LineMap(
        segments=rng.uniform(-20, 20, (7, 4)),
        points=rng.uniform(-5, 5, (30, 2)),
        provenance={
            "builder": "separated",
            "scans": np.int64(12),
            "T_world_map": np.array([1.0, 2.0, 0.5]),
        },
    )


def test_round_trip(tmp_path: Path) -> None:
    m = _map()
    path = write_map(tmp_path / "m.json", m)
    back = read_map(path)
    np.testing.assert_allclose(back.segments, m.segments, atol=1e-6)
    assert back.points is not None and m.points is not None
    np.testing.assert_allclose(back.points, m.points, atol=1e-6)
    assert back.frame == "map" and back.units == "m"
    assert back.provenance["scans"] == 12 and back.provenance["T_world_map"] == [1.0, 2.0, 0.5]
    assert not list(tmp_path.glob("*.tmp*"))  # nothing half-written left behind


def test_round_trip_without_points(tmp_path: Path) -> None:
    m = LineMap(segments=np.array([[0.0, 0.0, 1.0, 0.0]]))
    assert read_map(write_map(tmp_path / "m.json", m)).points is None


BAD = {
    "truncated": lambda t: t[: len(t) // 2],
    "not json": lambda t: "hello",
    "wrong format": lambda t: t.replace("freewalk-linemap", "other"),
    "bad row": lambda t: t.replace('"segments":[[', '"segments":[["x",', 1),
    "short row": lambda t: '{"format":"freewalk-linemap","version":1,"segments":[[1,2,3]]}',
    "nan": lambda t: '{"format":"freewalk-linemap","version":1,"segments":[[1,2,3,NaN]]}',
    "version": lambda t: t.replace('"version":1', '"version":7'),
    "units": lambda t: t.replace('"units":"m"', '"units":"ft"'),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_corrupt_files_raise_map_error_naming_the_file(tmp_path: Path, name: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(BAD[name](map_to_json(_map())))
    with pytest.raises(MapError) as err:
        read_map(path)
    assert str(path) in str(err.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(MapError, match="no such map file"):
        read_map(tmp_path / "nope.json")
