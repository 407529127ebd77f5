"""The ``euler2d`` validation studies through ``benchsuite validate``: registration, stored units, reuse.

The studies' own reports are tested in ``test_euler2d.py`` on made-up data; here, the harness's side:
every study is listed, a cheap one (the mesh study on the coarse level, a fraction of a second)
stores its units on the first run, rebuilds its report from them on the second and recomputes them
with ``--force``, and every committed euler2d report is rebuilt from its committed units without
computing anything.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from benchsuite.cli import main
from benchsuite.plugins import default_registry

ROOT = Path(__file__).resolve().parents[2]
STUDIES = ["euler2d-ct5", "euler2d-mesh", "euler2d-responses", "euler2d-steady", "euler2d-transonic-dip"]


def _validate(capsys, *args) -> dict:
    assert main(["validate", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_validate_lists_every_euler2d_study(capsys):
    listed = {s["name"]: s for s in _validate(capsys)["studies"]}
    assert set(STUDIES) <= set(listed)
    assert listed["euler2d-transonic-dip"]["out"] == "isogai-a/euler2d/transonic-dip"
    assert listed["euler2d-steady"]["options"]["levels"] == "coarse,medium,fine"
    assert all(listed[n]["solver"] == "euler2d" and listed[n]["cost"] for n in STUDIES)
    assert main(["validate"]) == 0
    text = capsys.readouterr().out
    assert all(n in text for n in STUDIES)


def test_a_second_run_reuses_the_units_and_force_recomputes_them(tmp_path, capsys):
    args = ["euler2d-mesh", "--reports", str(tmp_path), "--set", "levels=coarse", "--set", "airfoils=naca0012",
            "--set", "figure="]
    first = _validate(capsys, *args)
    assert (first["units_computed"], first["units_reused"]) == (1, 0)
    out = tmp_path / "meshes" / "euler2d"
    [unit] = (out / "units" / "mesh-quality").glob("*.json")
    record = json.loads(unit.read_text())
    assert record["config"]["airfoil"] == "naca0012" and record["meta"]["commit"]
    report = (out / "report.md").read_text()
    second = _validate(capsys, *args)
    assert (second["units_computed"], second["units_reused"]) == (0, 1)
    assert second["meshes"] == first["meshes"]  # read back exactly as computed
    assert (out / "report.md").read_text().split("- Machine:")[1] == report.split("- Machine:")[1]
    forced = _validate(capsys, *args, "--force")
    assert (forced["units_computed"], forced["units_reused"]) == (1, 0)


def test_an_unknown_option_names_the_known_ones(tmp_path, capsys):
    assert main(["validate", "euler2d-mesh", "--reports", str(tmp_path), "--set", "level=coarse"]) != 0
    assert "known: airfoils, figure, levels" in capsys.readouterr().err


@pytest.mark.parametrize("name", STUDIES)
def test_each_committed_report_is_rebuilt_from_its_committed_units(name, tmp_path):
    """Issue 20, item 6: the units behind every committed euler2d report are committed beside it, so
    a fresh clone rebuilds the report without computing (and no unit is over 1 MB)."""
    from benchsuite.validate import run_study

    study = default_registry().study(name)
    units = ROOT / "reports" / study.out / "units"
    assert units.is_dir(), f"{units}: the committed report's units are missing"
    assert max(p.stat().st_size for p in units.rglob("*.json")) < 1_000_000
    shutil.copytree(units, tmp_path / study.out / "units")
    _, ctx = run_study(study, tmp_path, quiet=True)
    assert ctx.computed == 0 and ctx.reused > 0
