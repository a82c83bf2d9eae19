"""The solved field in the fused scene: dbsplan.fusion puts an |E| volume on
vtkDBSMultiVolumeMapper's field port (its own transfer function) instead of
the parametric ellipsoids, and the picture shows it at the contact."""
import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk
from vtkmodules.vtkCommonDataModel import vtkImageData

from dbsplan.views import fusion, offscreen
from dbsplan.vtkDBSRendering import vtkDBSMultiVolumeMapper

from test_render_fused import FOCUS, LEADS, phantom

SIZE = (240, 240)


def point_source_field(centre, spacing=0.25, half=6.0, radius_at_threshold=3.0):
    """|E| of a point source, 0.2 V/mm at `radius_at_threshold` mm."""
    n = int(2 * half / spacing) + 1
    idx = np.arange(n) * spacing - half
    z, y, x = np.meshgrid(idx, idx, idx, indexing="ij")
    r2 = np.maximum(x ** 2 + y ** 2 + z ** 2, 0.4)
    values = (0.2 * radius_at_threshold ** 2 / r2).astype(np.float32)
    image = vtkImageData()
    image.SetDimensions(n, n, n)
    image.SetSpacing(spacing, spacing, spacing)
    image.SetOrigin(*(np.asarray(centre) - half))
    image.GetPointData().SetScalars(numpy_to_vtk(values.ravel(), deep=True))
    return image


def warm_changes(pixels, reference):
    """Pixels that the field changed (RGB difference > 60) to a warm colour."""
    a, b = pixels.astype(int), reference.astype(int)
    changed = np.abs(a - b)[..., :3].sum(axis=2) > 60
    return changed & (a[..., 0] - a[..., 2] > 60)


def test_solved_field_replaces_the_ellipsoids_and_shows():
    mri, ct, ct_to_mri = phantom()
    lead = LEADS[1]
    centre = fusion.contact_fields(lead)[0][0]
    # 0.2 V/mm at 5 mm: about 6 pixels across at this scale (the whole head).
    field = point_source_field(centre, half=8.0, radius_at_threshold=5.0)
    volume = fusion.fused_volume(mri, ct, ct_to_mri, [lead], field_image=field)
    mapper = volume.GetMapper()
    assert mapper.GetNumberOfFields() == 0  # no parametric ellipsoids
    assert mapper.GetInputDataObject(vtkDBSMultiVolumeMapper.FieldPort, 0) is field

    def picture(**options):
        window = fusion.fused_scene(mri, ct, ct_to_mri, [lead], centre, SIZE, **options)
        image = offscreen.capture(window)
        m = window.GetRenderers().GetFirstRenderer().GetVolumes().GetLastProp().GetMapper()
        assert m.GetLastRenderSucceeded()
        window.Finalize()
        w, h, _ = image.GetDimensions()
        return offscreen.numpy_view(image).reshape(h, w, -1)

    with_field = picture(field_image=field)
    without = picture(fields=False)
    # The field adds orange-yellow where the scene had none, around the
    # contact at the picture's centre.
    added = warm_changes(with_field, without)
    assert added.sum() > 30, added.sum()
    rows, cols = np.nonzero(added)
    assert abs(rows.mean() - SIZE[1] / 2) < SIZE[1] / 4
    assert abs(cols.mean() - SIZE[0] / 2) < SIZE[0] / 4
