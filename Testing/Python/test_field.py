"""The field from Python: conductivity table, a 3389 lead solved in its box
(voltage- and current-controlled, floating and insulating neighbours),
`dbsplan solve` and the `field` case output, and their errors."""
import subprocess
import sys

import numpy as np
import pytest
from vtkmodules.util.numpy_support import vtk_to_numpy

from conftest import write_case
from dbsplan import field as fieldmodel
from dbsplan import imageio, leads
from dbsplan.case import Contact, Lead


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "dbsplan", *map(str, args)],
                          capture_output=True, text=True)


def lead(state="cathode", amplitude=-1.0, unit="V", index=1):
    return leads.vtk_lead(Lead(name="l", model="Medtronic 3389", target=[0.0, 0.0, 0.0],
                               entry=[0.0, 10.0, 60.0],
                               contacts=[Contact(index, state, amplitude, unit)]))


def test_conductivity_table():
    table = fieldmodel.conductivities()
    assert table["brain"] == pytest.approx(0.2)
    assert table["insulation"] == 0.0
    assert table["csf"] > table["grey_matter"] > table["white_matter"]


def test_voltage_and_current_controlled_agree():
    v = fieldmodel.solve_lead(lead(), half_size=4.0, spacing=0.25)
    (c,) = v.contacts
    # A cathode at -1 V drives current from the grounded box into the contact.
    assert c.current_a < 0 and 200 < c.impedance_ohm < 5000, c
    assert v.vta_mm3 > 1.0 and v.residual < 1e-9
    i = fieldmodel.solve_lead(lead(amplitude=1e3 * c.current_a, unit="mA"), half_size=4.0,
                              spacing=0.25)
    (ci,) = i.contacts
    assert ci.potential_v == pytest.approx(-1.0, rel=1e-6)
    assert ci.impedance_ohm == pytest.approx(c.impedance_ohm, rel=1e-6)
    assert i.vta_mm3 == pytest.approx(v.vta_mm3, rel=1e-6)


def test_floating_neighbours_lower_the_impedance():
    floating = fieldmodel.solve_lead(lead(), half_size=4.0, spacing=0.25, inactive="floating")
    insulating = fieldmodel.solve_lead(lead(), half_size=4.0, spacing=0.25, inactive="insulating")
    # Floating metal shortcuts part of the tissue: more current, lower impedance.
    assert floating.contacts[0].impedance_ohm < insulating.contacts[0].impedance_ohm


def test_all_contacts_off_is_an_error():
    with pytest.raises(fieldmodel.FieldError, match="nothing to solve"):
        fieldmodel.solve_lead(lead(state="off", amplitude=0.0))


def test_solve_cli_writes_volumes_and_report(tmp_path, small_case):
    out = tmp_path / "out"
    result = run_cli("solve", write_case(tmp_path, small_case), "-o", out)
    assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == ["field_magnitude.nii.gz", "field_potential.nii.gz", "report.md",
                     "vta.nii.gz"], names
    report = (out / "report.md").read_text()
    assert "## Field" in report and "impedance (Ω)" in report and "VTA (mm³)" in report
    magnitude = imageio.read_image(out / "field_magnitude.nii.gz")
    potential = imageio.read_image(out / "field_potential.nii.gz")
    assert magnitude.GetDimensions() == (40, 40, 40)
    e = vtk_to_numpy(magnitude.GetPointData().GetScalars())
    v = vtk_to_numpy(potential.GetPointData().GetScalars())
    assert e.max() > 0.02 and np.all(np.isfinite(e))
    # Cathode at -3 V, ground 0: the maximum principle bounds the potential.
    assert v.min() >= -3.0 - 1e-5 and v.max() <= 1e-5


def test_solve_cli_without_active_contact_fails(tmp_path, small_case):
    small_case["leads"][0]["contacts"] = []
    result = run_cli("solve", write_case(tmp_path, small_case), "-o", tmp_path / "out")
    assert result.returncode == 2 and "nothing to solve" in result.stderr
    small_case["outputs"] = ["field"]
    result = run_cli("run", write_case(tmp_path, small_case), "-o", tmp_path / "out")
    assert result.returncode == 2 and "needs a lead with an active contact" in result.stderr
