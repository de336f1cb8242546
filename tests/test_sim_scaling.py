"""The scaling study: factor parsing, process-pool and Dask runs agree with serial runs."""

import json

import pytest

from egg.cli import main
from egg.contracts import design as design_contract
from egg.contracts import scaling as scaling_contract
from egg.contracts.design import cylinder_grid
from egg.contracts.scaling import Case
from egg.errors import EggValueError
from egg.sim.scaling import parse_factors, run_case, run_study, summarise


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    return cylinder_grid(tmp_path_factory.mktemp("cylinder"), n_members=4, points=21)


@pytest.fixture(scope="module")
def path(design, tmp_path_factory):
    return design_contract.write(tmp_path_factory.mktemp("design") / "design.json", design)


def test_parse_factors():
    assert parse_factors("1..6") == [1, 2, 3, 4, 5, 6]
    assert parse_factors("1..2:0.5") == [1.0, 1.5, 2.0]
    assert parse_factors("1, 2.5,5") == [1.0, 2.5, 5.0]
    for bad in ("0..3", "a..b", "", "3..1"):
        with pytest.raises(EggValueError):
            parse_factors(bad)


def test_process_pool_matches_serial_and_summary_ranks_materials(design):
    rows = run_study(design, [1.0, 5.0], ["poplar-plywood", "birch-plywood"], points=16, workers=2)
    assert len(rows) == 8 and all(r.converged for r in rows)
    serial = run_case(design, "birch-plywood", 5.0, True, points=16)
    par = next(r for r in rows if r.material == "birch-plywood" and r.scale == 5.0 and r.gravity)
    assert par.nrmse == pytest.approx(serial.nrmse, rel=1e-12)
    s = summarise(rows, compare_at=5.0)
    assert s.ranking == ("poplar-plywood", "birch-plywood")
    assert s.material("poplar-plywood").specific_modulus == pytest.approx(7.6e9 / 430)


def test_dask_local_cluster_matches_serial(design):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        rows = run_study(design, [2.0], ["limewood"], points=16, client=client)
    serial = [run_case(design, "limewood", 2.0, g, points=16) for g in (False, True)]
    assert [r.gravity for r in rows] == [False, True]
    for r, s in zip(rows, serial):
        assert r.converged and r.nrmse == pytest.approx(s.nrmse, rel=1e-12)


def test_unknown_material_fails_before_any_work(design):
    with pytest.raises(EggValueError, match="unknown material"):
        run_study(design, [1.0], ["unobtainium"], workers=1)


def test_cli_scale_writes_table_and_plots(path, tmp_path, capsys):
    rc = main(["scale", str(path), "--factors", "1,3", "--materials", "poplar-plywood", "--points", "16",
               "--workers", "1", "--out", str(tmp_path / "study")])
    assert rc == 0
    doc = json.loads((tmp_path / "study" / "scaling.json").read_text())
    assert len(doc["rows"]) == 4 and doc["schema"] == "egg.scaling/1"
    assert doc["design"]["path"] == str(path)
    study = scaling_contract.read(tmp_path / "study" / "scaling.json")
    assert study.to_dict() == doc
    assert study.pictures == {"nrmse_vs_scale": "nrmse_vs_scale.png", "materials": "materials.png"}
    # without gravity the shape is exactly similar: NRMSE independent of f (SCF 2020, Section 5)
    ng = study.material("poplar-plywood").nrmse_no_gravity
    assert ng[3.0] == pytest.approx(ng[1.0], rel=1e-9)
    assert (tmp_path / "study" / "nrmse_vs_scale.png").is_file()
    assert (tmp_path / "study" / "materials.png").is_file()
    assert (tmp_path / "study" / "scaling.csv").read_text().startswith("material,")
    assert "ranking" in capsys.readouterr().out


def test_cli_scale_on_a_dask_scheduler_address(path, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        rc = main(["scale", str(path), "--factors", "2", "--materials", "limewood", "--points", "16",
                   "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "study")])
    assert rc == 0
    rows = json.loads((tmp_path / "study" / "scaling.json").read_text())["rows"]
    assert len(rows) == 2 and all(r["converged"] for r in rows)


def test_cli_scale_unreachable_scheduler_is_a_clear_error(path, tmp_path, capsys):
    pytest.importorskip("distributed")
    rc = main(["scale", str(path), "--factors", "1", "--materials", "limewood",
               "--scheduler", "tcp://127.0.0.1:1", "--scheduler-timeout", "1", "--out", str(tmp_path / "study")])
    assert rc == 2
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err
    assert not (tmp_path / "study" / "scaling.json").exists()


def test_broken_design_fails_before_any_work(design):
    doc = design.to_dict()
    doc.update(supports=[], connections=[], notches=[], members=doc["members"][:1])
    doc["members"][0]["connections"] = []
    broken = design_contract.from_dict(doc)
    with pytest.raises(EggValueError, match="no supports"):
        run_study(broken, [1.0], ["limewood"], workers=1)


def test_materials_are_ranked_by_the_change_self_weight_makes_issue_13():
    """The ranking at f = 5 is by |NRMSE with gravity / NRMSE without - 1| (the collapse
    criterion's measure): a material whose shape without gravity lies nearer the design (here
    "birch-plywood", 2.0 mm) but which sags more (+20%) ranks below ones that sag less, and so
    does one that self-weight pulls nearer the design by more (-30%, "beech")."""
    def case(m, f, g, nrmse):
        return Case(m, f, g, True, 10, nrmse, nrmse, 2 * nrmse, 1e6, 0, "converged", 1.0, 0.0, False)

    rows = [case("birch-plywood", 5.0, False, 2.0e-3), case("birch-plywood", 5.0, True, 2.4e-3),
            case("poplar-plywood", 5.0, False, 2.3e-3), case("poplar-plywood", 5.0, True, 2.5e-3),
            case("limewood", 5.0, False, 2.2e-3), case("limewood", 5.0, True, 2.25e-3),
            case("beech", 5.0, False, 3.0e-3), case("beech", 5.0, True, 2.1e-3)]
    s = summarise(rows, compare_at=5.0)
    assert s.ranking == ("limewood", "poplar-plywood", "birch-plywood", "beech")
    assert s.material("birch-plywood").gravity_change(5.0) == pytest.approx(0.2)
    assert s.material("beech").gravity_change(5.0) == pytest.approx(-0.3)
    # a material whose run without gravity failed is not ranked
    rows[4] = Case("limewood", 5.0, False, False, 300, float("nan"), float("nan"), float("nan"), float("nan"), 0,
                   "iteration limit reached", 1.0)
    assert summarise(rows, compare_at=5.0).ranking == ("poplar-plywood", "birch-plywood", "beech")
