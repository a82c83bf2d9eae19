"""Render baselines of vtkDBSMultiVolumeMapper on the head phantom: MRI only,
fused MRI + CT, maximum intensity, iso-surface, clipping, brain mode with two
leads, field overlay, anisotropic spacing and a rotated CT. 200 x 200 pixels
each, fixed camera."""
import functools

import numpy as np
import pytest
from vtkmodules.util.numpy_support import numpy_to_vtk
from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPlane
from vtkmodules.vtkCommonMath import vtkMatrix4x4

from dbsplan import imageio, testing
from dbsplan.case import Contact, Lead
from dbsplan.views import fusion, scene
from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource

THRESHOLD = 10.0
SIZE = (200, 200)
FOCUS = (0.0, -3.0, -4.0)

LEADS = [
    Lead(name="left", model="Medtronic 3389", target=[-12.0, -3.0, -4.0], entry=[-35.0, 25.0, 62.0],
         contacts=[Contact(index=1, state="cathode", amplitude=-2.5)]),
    Lead(name="right", model="Medtronic 3389", target=[12.0, -3.0, -4.0], entry=[35.0, 25.0, 62.0],
         contacts=[Contact(index=2, state="cathode", amplitude=-3.0),
                   Contact(index=3, state="anode", amplitude=1.0)]),
]


@functools.lru_cache(maxsize=4)
def phantom(spacing=(3.0, 3.0, 3.0), dims=(64, 64, 64), ct_rotation=(4.0, -3.0, 6.0)):
    """(brain-masked MRI, CT in its own frame, CT -> MRI matrix)."""
    source = vtkDBSHeadPhantomSource()
    source.SetDimensions(*dims)
    source.SetSpacing(*spacing)
    source.SetCTRotation(*ct_rotation)
    source.SetSeed(2)
    outputs = []
    for port in (source.MRIPort, source.CTPort, source.LabelPort):
        source.Update(port)
        image = vtkImageData()
        image.DeepCopy(source.GetOutput(port))
        outputs.append(image)
    mri, ct, labels = outputs
    values = imageio.scalars(labels)
    brain = (values >= source.GreyMatter) & (values <= source.RightSTN)
    matrix = vtkMatrix4x4()
    source.GetCTToMRIMatrix(matrix)
    ct_to_mri = np.array([[matrix.GetElement(r, c) for c in range(4)] for r in range(4)])
    return fusion.brain_masked(mri, brain), ct, ct_to_mri


def window_of(volume, leads=()):
    return scene.volume_window(volume, leads, FOCUS, SIZE, zoom=1.3)


def check(window, name):
    testing.compare_with_baseline(window, name, THRESHOLD)
    mapper = window.GetRenderers().GetFirstRenderer().GetVolumes().GetLastProp().GetMapper()
    assert mapper.GetLastRenderSucceeded()


def test_mri_only():
    mri, _, _ = phantom()
    check(window_of(fusion.fused_volume(mri, sample_distance=1.0)), "MultiVolumeMRI")


def test_fused_mri_ct():
    mri, ct, m = phantom()
    check(window_of(fusion.fused_volume(mri, ct, m, sample_distance=1.0)), "MultiVolumeFused")


def test_maximum_intensity():
    mri, ct, m = phantom()
    volume = fusion.fused_volume(mri, ct, m, sample_distance=1.0)
    volume.GetMapper().SetBlendModeToMaximumIntensity()
    check(window_of(volume), "MultiVolumeMIP")


def test_iso_surface():
    mri, ct, m = phantom()
    volume = fusion.fused_volume(mri, ct, m, sample_distance=0.5)
    mapper = volume.GetMapper()
    mapper.GetInputProperty(0).GetIsoSurfaceValues().SetValue(0, 1.0)
    mapper.GetInputProperty(1).GetIsoSurfaceValues().SetValue(0, 600.0)
    mapper.SetBlendModeToIsoSurface()
    check(window_of(volume), "MultiVolumeIso")


def test_clipping():
    # Clip box removes the right half (x > 0); a coronal plane keeps y < 10.
    mri, ct, m = phantom()
    plane = vtkPlane()
    plane.SetOrigin(0.0, 10.0, 0.0)
    plane.SetNormal(0.0, -1.0, 0.0)
    volume = fusion.fused_volume(mri, ct, m, sample_distance=1.0, clipping_planes=[plane])
    volume.GetMapper().SetClipBox(-200, 0, -200, 200, -200, 200)
    volume.GetMapper().ClipBoxEnabledOn()
    check(window_of(volume), "MultiVolumeClip")


def test_brain_mode_with_two_leads():
    mri, ct, m = phantom()
    volume = fusion.fused_volume(mri, ct, m, LEADS, fields=False, sample_distance=1.0)
    assert volume.GetMapper().GetBrainMode()
    check(window_of(volume, LEADS), "MultiVolumeBrainMode")


def test_field_overlay():
    # Parametric fields around the active contacts and a field volume (a
    # Gaussian "potential" around the right target) with its own colours.
    # Cut open coronally through the targets so the fields inside show.
    mri, ct, m = phantom()
    cut = vtkPlane()
    cut.SetOrigin(0.0, -3.0, 0.0)
    cut.SetNormal(0.0, -1.0, 0.0)
    volume = fusion.fused_volume(mri, ct, m, LEADS, sample_distance=1.0, clipping_planes=[cut])
    n = 24
    z, y, x = (np.mgrid[0:n, 0:n, 0:n] - (n - 1) / 2.0) * 1.0
    field = vtkImageData()
    field.SetDimensions(n, n, n)
    field.SetOrigin(12.0 - 11.5, -3.0 - 11.5, 6.0 - 11.5)
    array = numpy_to_vtk(np.exp(-(x * x + y * y + z * z) / 30.0).astype(np.float32).ravel(),
                         deep=True)
    field.GetPointData().SetScalars(array)
    mapper = volume.GetMapper()
    mapper.SetFieldInputData(field)
    from test_render_multivolume import tissue_property
    mapper.SetInputProperty(2, tissue_property(0.3, 1.0, (0.1, 0.4, 1.0), (0.3, 1.0, 1.0), 0.5))
    check(window_of(volume, LEADS), "MultiVolumeField")


def test_anisotropic_spacing():
    mri, ct, m = phantom(spacing=(2.6, 3.2, 4.0), dims=(74, 60, 48))
    check(window_of(fusion.fused_volume(mri, ct, m, LEADS, sample_distance=1.0), LEADS),
          "MultiVolumeAnisotropic")


def test_rotated_ct():
    mri, ct, m = phantom(ct_rotation=(25.0, -15.0, 30.0))
    check(window_of(fusion.fused_volume(mri, ct, m, sample_distance=1.0)), "MultiVolumeRotatedCT")


def test_rotated_ct_without_its_matrix_differs():
    # The CT placed without ct_to_mri is not the baseline: the matrix is used.
    mri, ct, m = phantom(ct_rotation=(25.0, -15.0, 30.0))
    with pytest.raises(AssertionError, match="differs from"):
        check(window_of(fusion.fused_volume(mri, ct, None, sample_distance=1.0)),
              "MultiVolumeRotatedCT")


@functools.lru_cache(maxsize=1)
def phantom_labels():
    """The phantom's tissue labels (uint8, the vtkDBSHeadPhantomSource Label enum)."""
    source = vtkDBSHeadPhantomSource()
    source.SetDimensions(64, 64, 64)
    source.SetSpacing(3.0, 3.0, 3.0)
    source.SetSeed(2)
    source.Update(source.LabelPort)
    labels = vtkImageData()
    labels.DeepCopy(source.GetOutput(source.LabelPort))
    return labels


def coronal_cut(y=-3.0):
    cut = vtkPlane()
    cut.SetOrigin(0.0, y, 0.0)
    cut.SetNormal(0.0, -1.0, 0.0)
    return cut


def test_label_volume():
    # The tissue labels over the fused scene, cut open through the targets:
    # both STNs (red left, green right) and the ventricles (blue, faint); the
    # other labels are transparent.
    from vtkmodules.vtkCommonDataModel import vtkPiecewiseFunction
    from vtkmodules.vtkRenderingCore import vtkColorTransferFunction, vtkVolumeProperty
    mri, ct, m = phantom()
    volume = fusion.fused_volume(mri, ct, m, LEADS, fields=False, sample_distance=1.0,
                                 clipping_planes=[coronal_cut()])
    colour = vtkColorTransferFunction()
    opacity = vtkPiecewiseFunction()
    entries = {vtkDBSHeadPhantomSource.Ventricles: ((0.2, 0.4, 1.0), 0.25),
               vtkDBSHeadPhantomSource.LeftSTN: ((1.0, 0.15, 0.1), 0.9),
               vtkDBSHeadPhantomSource.RightSTN: ((0.1, 1.0, 0.2), 0.9)}
    for label in range(vtkDBSHeadPhantomSource.NumberOfLabels):
        rgb, a = entries.get(label, ((0.0, 0.0, 0.0), 0.0))
        colour.AddRGBPoint(label, *rgb)
        opacity.AddPoint(label, a)
    prop = vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    mapper = volume.GetMapper()
    mapper.SetLabelInputData(phantom_labels())
    mapper.SetInputProperty(mapper.LabelPort, prop)
    check(window_of(volume, LEADS), "MultiVolumeLabels")


def test_shading_and_gradient_opacity():
    # Shaded brain and skull (headlight), the skull with gradient opacity
    # (its flat interior fades, its surfaces stay), cut open coronally.
    from vtkmodules.vtkCommonDataModel import vtkPiecewiseFunction
    mri, ct, m = phantom()
    volume = fusion.fused_volume(mri, ct, m, fields=False, sample_distance=1.0,
                                 clipping_planes=[coronal_cut()])
    mapper = volume.GetMapper()
    # The phantom's MRI is noisy: its gradients point everywhere, so it gets
    # a soft light (no specular); the skull a harder one.
    for port, (ambient, diffuse, specular) in ((0, (0.6, 0.5, 0.0)), (1, (0.3, 0.7, 0.4))):
        prop = mapper.GetInputProperty(port)
        prop.ShadeOn()
        prop.SetAmbient(ambient)
        prop.SetDiffuse(diffuse)
        prop.SetSpecular(specular)
        prop.SetSpecularPower(15.0)
    go = vtkPiecewiseFunction()
    go.AddPoint(0.0, 0.2)
    go.AddPoint(150.0, 1.0)
    mapper.GetInputProperty(1).SetGradientOpacity(go)
    check(window_of(volume), "MultiVolumeShaded")


def test_first_hit_normal():
    # The outward normal of the first hit as RGB = n * 0.5 + 0.5: skull (CT
    # iso 600) and, through the coronal cut, the cut face (brain and skull),
    # which takes the cutting plane's outward normal (0, 1, 0): light green.
    mri, ct, m = phantom()
    volume = fusion.fused_volume(mri, ct, m, sample_distance=0.5, clipping_planes=[coronal_cut()])
    mapper = volume.GetMapper()
    mapper.GetInputProperty(0).GetIsoSurfaceValues().SetValue(0, 1.0)
    mapper.GetInputProperty(1).GetIsoSurfaceValues().SetValue(0, 600.0)
    mapper.SetBlendModeToFirstHitNormal()
    check(window_of(volume), "MultiVolumeFirstHitNormal")
