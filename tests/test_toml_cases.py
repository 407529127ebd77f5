"""The TOML case reader's [published] section: an experiment's flutter-point table."""

import pytest

from benchsuite_plugins.cases.toml_cases import CaseFileError, case_dir, load_case

POINT = "\n[[published.flutter_points]]\nmach = 0.9\nmu = 140.0\nflutter_speed_index = 0.37\nfrequency_ratio = 0.42\n"


def _case(tmp_path, extra: str):
    f = tmp_path / "pts.toml"
    f.write_text((case_dir() / "typical-section.toml").read_text() + '\n[published]\nsource = "a test"\n' + extra)
    return f


def test_flutter_points_are_read(tmp_path):
    c = load_case(_case(tmp_path, POINT + POINT.replace("0.9\n", "0.0\n") + 'density = 0.1\nspeed = 300.0\nsource = "b"\n'))
    pts = c.published["flutter_points"]
    assert len(pts) == 2 and pts[0] == {"mach": 0.9, "mu": 140.0, "flutter_speed_index": 0.37, "frequency_ratio": 0.42}
    assert pts[1]["mach"] == 0.0 and pts[1]["speed"] == 300.0 and pts[1]["source"] == "b"


@pytest.mark.parametrize("extra, needle", [
    (POINT.replace("mu = 140.0\n", ""), "point 1 lacks 'mu'"),
    (POINT + POINT.replace("0.37", "-0.37"), "point 2 key 'flutter_speed_index' should be a positive number"),
    (POINT.replace("0.42", '"fast"'), "key 'frequency_ratio' should be a positive number"),
    (POINT.replace("mu = 140.0", "mu = true"), "key 'mu' should be a positive number"),
    (POINT + "speed = 0\n", "key 'speed' should be a positive number"),
    (POINT + "alpha = 1.0\n", "unknown key 'alpha'"),
    (POINT + "source = 3\n", "key 'source' should be a string"),
    ("flutter_points = 3\n", "should be a list of tables"),
    ("flutter_points = []\n", "should be a list of tables"),
])
def test_malformed_flutter_points_are_one_clear_error(tmp_path, extra, needle):
    with pytest.raises(CaseFileError, match="flutter_points") as err:
        load_case(_case(tmp_path, extra))
    assert needle in str(err.value) and "pts.toml" in str(err.value) and "\n" not in str(err.value)
