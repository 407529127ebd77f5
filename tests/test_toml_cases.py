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


def test_published_notes_and_the_limits_source_are_read_and_checked(tmp_path):
    """``notes`` (statements a sweep report prints) and ``stability_source`` (where the limits come from,
    when that is not the table's ``source``): read as given, anything else one clear error."""
    text = 'stability_source = "Figs. 10-11"\nnotes = ["dt = 0.002 s is N = 26"]\n'
    c = load_case(_case(tmp_path, text))
    assert c.published["notes"] == ["dt = 0.002 s is N = 26"] and c.published["stability_source"] == "Figs. 10-11"
    with pytest.raises(CaseFileError, match="'notes' should be a list of strings"):
        load_case(_case(tmp_path, "notes = [1]\n"))
    with pytest.raises(CaseFileError, match="'stability_source' should be a string"):
        load_case(_case(tmp_path, "stability_source = 2\n"))


def test_the_agard_case_quotes_the_paper_s_wing_statements():
    """The paper's statements on the wing (Zhang, Jiang & Ye 2007, sec. 5, Figs. 10-11) beside the
    experiment's table: the N their figures show stable bracket each scheme's limit."""
    c = load_case(case_dir() / "agard445.6.toml")
    lim = c.published["stability_limits"]
    assert set(lim) == {"ca-rk", "ia-rk", "hlm2", "hlm4", "ealm2", "ealm4"}
    assert "stable at 35" in lim["ia-rk"] and "unstable at 26" in lim["hlm2"] and "unstable at 52" in lim["ealm2"]
    assert any("N = 26" in n for n in c.published["notes"]) and "Figs. 10" in c.published["stability_source"]


def test_published_natural_frequency_sets_are_read_and_checked(tmp_path):
    """``[published.natural_frequencies_hz]``: named sets of a tested structure's frequencies (Hz)."""
    c = load_case(_case(tmp_path, "[published.natural_frequencies_hz]\nmeasured = [9.6, 38.1]\n"))
    assert c.published["natural_frequencies_hz"] == {"measured": [9.6, 38.1]}
    for bad in ("measured = [9.6, -1.0]", "measured = []", 'measured = ["9.6"]', "measured = 9.6"):
        with pytest.raises(CaseFileError, match="'natural_frequencies_hz' should be a table of lists of positive"):
            load_case(_case(tmp_path, f"[published.natural_frequencies_hz]\n{bad}\n"))
    assert load_case(case_dir() / "agard445.6.toml").published["natural_frequencies_hz"]["measured"] == \
        [9.60, 38.10, 50.70, 98.50]   # Yates (1987), NASA TM-100492
