# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""vtkDBSTetraMesher through the case: the `mesh` output and `./dbsplan mesh`,
the case's meshing section, and every piece of the demo's leads meshed (the
analytic shapes, IO and bad inputs are in test_meshing.py)."""
import pytest

from conftest import write_case
from dbsplan import meshquality
from dbsplan import leads as dbs_leads
from test_meshing import _fails, mesh


# -- the case output and the CLI ---------------------------------------------------------------

def test_mesh_cli_writes_mesh_and_quality(tmp_path, small_case):
    from dbsplan.cli import main
    small_case["inputs"]["phantom"].update({"dimensions": [48, 48, 48], "spacing": [4.5, 4.5, 4.5]})
    small_case["meshing"] = {"cell_size": 8.0, "facet_size": 6.0, "lead_cell_size": 0.5}
    case = write_case(tmp_path, small_case)
    out = tmp_path / "out"
    assert main(["mesh", str(case), "-o", str(out), "-q"]) == 0
    for name in ("mesh.mesh", "mesh.vtu", "mesh_quality.md", "mesh_quality.json", "mesh.png"):
        assert (out / name).is_file(), name
    assert not (out / "report.md").exists()
    text = (out / "mesh_quality.md").read_text()
    assert "right/contact 2" in text and "watertight" in text
    import json
    q = json.loads((out / "mesh_quality.json").read_text())
    assert q["cells"] > 0 and len(q["contacts"]) == 4


def test_case_meshing_section_is_validated(tmp_path, small_case):
    from dbsplan.case import CaseError, load_case
    small_case["outputs"] = ["mesh"]
    small_case["meshing"] = {"cell_size": 0}
    with pytest.raises(CaseError, match="meshing.cell_size: value 0 must be > 0"):
        load_case(write_case(tmp_path, small_case))
    small_case["meshing"] = {"cell_sise": 1}
    with pytest.raises(CaseError, match="cell_sise"):
        load_case(write_case(tmp_path, small_case))
    small_case["meshing"] = {"perturb": 1}
    with pytest.raises(CaseError, match="meshing.perturb: expected true or false"):
        load_case(write_case(tmp_path, small_case))
    small_case["meshing"] = {"cell_size": 2.5, "seed": 4, "exude": False}
    case = load_case(write_case(tmp_path, small_case))
    assert case.meshing == {"CellSize": 2.5, "Seed": 4, "Exude": False}


# -- every part meshed (initial points on every lead piece and image component) ------------

def demo_lead_labels(tmp_path):
    """The demo's lead label image (96^3 phantom at 2.25 mm, two 3389 leads) and
    its case leads, through the plan's own stages."""
    from dbsplan.case import load_case
    from dbsplan.pipeline import Plan
    from dbsplan.resources import resource
    case = load_case(resource("Cases") / "demo.json")
    case.outputs = ["lead_labels"]
    plan = Plan(case, tmp_path, show_progress=False)
    plan.run()
    return plan.values["lead_labels"], case.leads


def test_demo_left_lead_tip_is_meshed(tmp_path):
    # At lead_cell_size 0.5 CGAL's own initial points (random rays from the
    # box centre) missed the left lead's tip insulation (1.6 mm^3 below
    # contact 0, a separate component of the insulation label): it was
    # meshed as brain and contact 0 reported +19 % area. Refinement alone
    # shows it; the optimisers are off to keep the test short.
    labels, case_leads = demo_lead_labels(tmp_path)
    vtk_leads = [dbs_leads.vtk_lead(lead) for lead in case_leads]
    grid, boundary = mesh(labels, vtk_leads, LeadCellSize=0.5, Perturb=False, Exude=False)
    q = meshquality.quality(grid, boundary, labels, case_leads)
    assert q["missing_lead_pieces"] == []
    tips = [p for p in q["lead_pieces"] if p["name"].endswith("/insulation") and p["piece"].startswith("s 0–")]
    assert len(tips) == 2 and all(p["in_domain"] and p["cells"] > 0 for p in tips), tips
    for c in q["contacts"]:
        assert abs(c["relative_error"]) < 0.02, c
    insulation = {r["name"]: r for r in q["labels"]}
    for lead in ("left", "right"):
        # tip, three gaps, the shaft: five pieces of insulation
        assert insulation[f"{lead}/insulation"]["mesh_components"] == 5, insulation[f"{lead}/insulation"]
    # CGAL's own initial points alone still miss it, and the mesher's
    # per-piece check names the piece.
    _fails(labels, r"lead piece left/insulation \(label 2, s 0-1.5 mm\) has no tetrahedron", vtk_leads,
           LeadCellSize=0.5, Perturb=False, Exude=False, SeedEveryPart=False)
