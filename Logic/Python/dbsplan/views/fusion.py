"""The fused 3D scene through DBS::Rendering's vtkDBSMultiVolumeMapper: the
brain from the (brain-masked) MRI, the skull from the CT through its CT->MRI
matrix, the field around the active contacts (the solved |E| volume on the
mapper's field port when there is one, else parametric ellipsoids), and the
leads as opaque geometry that the rays stop at.

    volume = fusion.fused_volume(masked_mri, ct, ct_to_mri, leads)
    volume = fusion.fused_volume(masked_mri, ct, ct_to_mri, leads, field_image=magnitude)
    window = fusion.fused_scene(masked_mri, ct, ct_to_mri, leads, focus, (512, 512))
"""
from typing import Sequence

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk
from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPiecewiseFunction
from vtkmodules.vtkRenderingCore import vtkColorTransferFunction, vtkVolume, vtkVolumeProperty
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (registers the OpenGL render window)

from .. import imageio
from ..catalogue import find_model
from ..leads import vtk_lead
from ..vtkDBSRendering import vtkDBSMultiVolumeMapper
from .presets import BONE_HU, volume_property
from .scene import coronal_cut, volume_window

# Contact states whose contacts carry a field (the active ones).
ACTIVE_STATES = ("cathode", "anode")


def brain_masked(mri: vtkImageData, brain: np.ndarray) -> vtkImageData:
    """A float copy of `mri` that is 0 outside `brain` (boolean, VTK point
    order) and at least a small positive value inside, so the fused rule's
    "MRI > 0" is exactly the mask."""
    values = imageio.scalars(mri).astype(np.float32).ravel()
    brain = np.asarray(brain).ravel()
    if brain.shape != values.shape:
        raise ValueError(f"brain mask has {brain.size} voxels, the MRI {values.size}")
    values = np.where(brain, np.maximum(values, 1e-3), 0.0).astype(np.float32)
    image = vtkImageData()
    image.CopyStructure(mri)
    image.SetDirectionMatrix(mri.GetDirectionMatrix())
    array = numpy_to_vtk(values, deep=True)
    array.SetName("mri")
    image.GetPointData().SetScalars(array)
    return image


def mri_property(mri: vtkImageData, preset_name: str = "t1-cutaway") -> vtkVolumeProperty:
    prop = volume_property(mri, preset_name)
    prop.ShadeOff()
    return prop


def ct_property(bone_hu: float = BONE_HU) -> vtkVolumeProperty:
    """Bone ivory, translucent at the bone threshold, denser towards cortical bone."""
    colour = vtkColorTransferFunction()
    colour.AddRGBPoint(bone_hu, 0.85, 0.78, 0.62)
    colour.AddRGBPoint(1500.0, 1.0, 0.98, 0.92)
    opacity = vtkPiecewiseFunction()
    opacity.AddPoint(bone_hu, 0.0)
    opacity.AddPoint(bone_hu + 200.0, 0.15)
    opacity.AddPoint(1500.0, 0.6)
    prop = vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(1.0)
    prop.SetInterpolationTypeToLinear()
    return prop


def field_property() -> vtkVolumeProperty:
    """Parametric fields: red-orange at the contact, yellow at the surface
    (rho = 1), transparent beyond."""
    colour = vtkColorTransferFunction()
    colour.AddRGBPoint(0.0, 1.0, 0.25, 0.05)
    colour.AddRGBPoint(1.0, 1.0, 0.9, 0.2)
    opacity = vtkPiecewiseFunction()
    opacity.AddPoint(0.0, 0.5)
    opacity.AddPoint(0.9, 0.25)
    opacity.AddPoint(1.0, 0.0)
    prop = vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(1.0)
    return prop


def efield_property(threshold: float = 0.2) -> vtkVolumeProperty:
    """The solved |E| (V/mm): transparent below half the VTA threshold, a
    thin yellow shell at the threshold (the VTA surface), orange to red and
    denser towards the contact (4 x the threshold and above)."""
    colour = vtkColorTransferFunction()
    colour.AddRGBPoint(0.5 * threshold, 1.0, 1.0, 0.3)
    colour.AddRGBPoint(threshold, 1.0, 0.85, 0.1)
    colour.AddRGBPoint(2.0 * threshold, 1.0, 0.45, 0.05)
    colour.AddRGBPoint(4.0 * threshold, 0.9, 0.1, 0.05)
    opacity = vtkPiecewiseFunction()
    opacity.AddPoint(0.0, 0.0)
    opacity.AddPoint(0.5 * threshold, 0.0)
    opacity.AddPoint(threshold, 0.35)
    opacity.AddPoint(2.0 * threshold, 0.6)
    opacity.AddPoint(4.0 * threshold, 0.9)
    prop = vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    # The field volume is fine (a few tenths of a mm); one unit of opacity per
    # 0.5 mm keeps the VTA a translucent shell, not an opaque blob.
    prop.SetScalarOpacityUnitDistance(0.5)
    prop.SetInterpolationTypeToLinear()
    return prop


def contact_fields(lead, radius_mm: float = 2.5):
    """(centre, axis, radius along, radius across) of an ellipsoid around each
    active contact of a case lead: centred on the contact (the middle of its
    catalogue interval on the lead axis), 1.4x longer along the lead, the
    shape of the reference's parametric field."""
    model = find_model(lead.model)
    frame = vtk_lead(lead)
    frame.Validate()
    axis = [0.0, 0.0, 0.0]
    frame.GetAxis(axis)
    fields = []
    for contact in lead.contacts:
        if contact.state not in ACTIVE_STATES:
            continue
        _, start, length = model.contacts[contact.index]
        centre = [0.0, 0.0, 0.0]
        frame.LeadToWorld([start + 0.5 * length, 0.0, 0.0], centre)
        fields.append((centre, axis, 1.4 * radius_mm, radius_mm))
    return fields


def fused_volume(mri: vtkImageData, ct: vtkImageData = None, ct_to_mri=None, leads=(),
                 brain_mode: bool = True, corridor_mm: float = 4.0, fields: bool = True,
                 sample_distance: float = None, clipping_planes=(),
                 bone_hu: float = BONE_HU, field_image: vtkImageData = None,
                 field_threshold: float = 0.2) -> vtkVolume:
    """vtkVolume with a vtkDBSMultiVolumeMapper of the brain-masked `mri` and
    (optionally) `ct` placed by the 4x4 `ct_to_mri` (CT frame -> MRI world).
    With `field_image` (the solved |E| in V/mm, dbsplan.field.resample) the
    field port shows it (efield_property) instead of the parametric
    ellipsoids."""
    mapper = vtkDBSMultiVolumeMapper()
    mapper.SetMRIInputData(mri)
    mapper.SetInputProperty(vtkDBSMultiVolumeMapper.MRIPort, mri_property(mri))
    if ct is not None:
        mapper.SetCTInputData(ct)
        mapper.SetInputProperty(vtkDBSMultiVolumeMapper.CTPort, ct_property(bone_hu))
        if ct_to_mri is not None:
            mapper.SetInputTransform(vtkDBSMultiVolumeMapper.CTPort, imageio.to_vtk_matrix(np.asarray(ct_to_mri, dtype=float)))
        mapper.SetBoneThreshold(bone_hu)
    mapper.SetBrainThreshold(0.0)
    mapper.SetSampleDistance(sample_distance or 0.5 * min(mri.GetSpacing()))
    for plane in clipping_planes:
        mapper.AddClippingPlane(plane)
    for lead in leads:
        mapper.AddLeadCorridor(list(map(float, lead.entry)), list(map(float, lead.target)),
                               corridor_mm)
        if fields and field_image is None:
            for centre, axis, along, across in contact_fields(lead):
                mapper.AddFieldEllipsoid(list(centre), list(axis), along, across)
    mapper.SetBrainMode(bool(brain_mode and leads))
    if mapper.GetNumberOfFields():
        mapper.SetFieldProperty(field_property())
    if field_image is not None and fields:
        # The field grid is axis-aligned in world mm (its own geometry).
        mapper.SetFieldInputData(field_image)
        mapper.SetInputProperty(vtkDBSMultiVolumeMapper.FieldPort,
                                efield_property(field_threshold))
    volume = vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(mapper.GetInputProperty(vtkDBSMultiVolumeMapper.MRIPort))
    return volume


def fused_scene(mri: vtkImageData, ct, ct_to_mri, leads, focus, size: Sequence[int],
                cut: bool = True, **options):
    """The fused volume with the leads, seen from anterior-right-superior;
    with `cut`, the head is cut open by a coronal plane through `focus` (the
    posterior half stays), so the leads and fields inside show."""
    planes = list(options.pop("clipping_planes", ()))
    if cut:
        planes.append(coronal_cut(focus))
    return volume_window(fused_volume(mri, ct, ct_to_mri, leads, clipping_planes=planes, **options),
                         leads, focus, size)
