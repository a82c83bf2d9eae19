"""Render baseline: the phantom MRI through VTK's vtkGPUVolumeRayCastMapper
with one lead, offscreen at 300 x 300: the snapshot output's scene (the fused
pictures use the project's own vtkDBSMultiVolumeMapper: test_render_fused.py)."""
import pytest

import conftest

from dbsplan import testing
from dbsplan.case import Contact, Lead
from dbsplan.views import snapshot

# vtkTesting's mean per-pixel error; llvmpipe is deterministic on one machine,
# the margin absorbs rounding between Mesa builds.
THRESHOLD = 10.0


def phantom_mri():
    return conftest.phantom_mri(64, 3.4)


LEAD = Lead(name="right", model="Medtronic 3389", target=[12.0, -3.0, -4.0], entry=[35.0, 25.0, 62.0],
            contacts=[Contact(index=1, state="cathode", amplitude=-2.0)])


def test_phantom_volume_with_lead():
    window = snapshot.scene(phantom_mri(), [LEAD], LEAD.target, (300, 300))
    testing.compare_with_baseline(window, "PhantomVolumeLead", THRESHOLD)


def test_harness_fails_on_a_different_image():
    # The same scene without the lead and another camera must not pass.
    window = snapshot.scene(phantom_mri(), [], [0.0, 40.0, 0.0], (300, 300))
    with pytest.raises(AssertionError, match="differs from"):
        testing.compare_with_baseline(window, "PhantomVolumeLead", THRESHOLD)


def test_missing_baseline_says_how_to_accept(tmp_path, monkeypatch):
    monkeypatch.setenv("DBSPLAN_BASELINE_DIR", str(tmp_path))
    window = snapshot.scene(phantom_mri(), [LEAD], LEAD.target, (120, 120))
    with pytest.raises(AssertionError, match="no baseline image .* accept it with: cp"):
        testing.compare_with_baseline(window, "NoSuchBaseline", THRESHOLD)
