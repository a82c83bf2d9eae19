# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Writes small DICOM series for the tests (pydicom, Debian python3-pydicom).

Every series is built from a numpy volume indexed [k, j, i] of stored values
and an explicit geometry in the DICOM patient system (LPS mm), so a test
knows the true voxel-to-world map and the true (rescaled) values. Options
break the series in the ways a reader must refuse or survive: shuffled file
names, per-slice positions (missing slices, non-uniform steps, gantry tilt),
per-slice orientations, truncated files, files without pixel data.
"""
import random
from pathlib import Path

import numpy as np
import pydicom
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.sequence import Sequence
from pydicom.uid import ExplicitVRLittleEndian, generate_uid

CT_IMAGE = "1.2.840.10008.5.1.4.1.1.2"
MR_IMAGE = "1.2.840.10008.5.1.4.1.1.4"
ENHANCED_MR_IMAGE = "1.2.840.10008.5.1.4.1.1.4.1"


def rotation(ax_deg=0.0, ay_deg=0.0, az_deg=0.0) -> np.ndarray:
    """A rotation matrix (x, then y, then z axis), for oblique acquisitions."""
    a, b, c = np.radians([ax_deg, ay_deg, az_deg])
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return rz @ ry @ rx


class Series:
    """A volume and its geometry. `axes` holds the row, column and slice
    direction (LPS unit vectors) as columns; `spacing` is (along rows, along
    columns, between slices) mm; `origin` the LPS centre of voxel (0, 0, 0)."""

    def __init__(self, volume, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), axes=None,
                 modality="MR", slope=1.0, intercept=0.0, number=1, description="T1",
                 uid=None, study_uid=None):
        self.volume = np.asarray(volume)
        self.spacing = np.asarray(spacing, float)
        self.origin = np.asarray(origin, float)
        self.axes = np.eye(3) if axes is None else np.asarray(axes, float)
        self.modality = modality
        self.slope = slope
        self.intercept = intercept
        self.number = number
        self.description = description
        self.uid = uid or generate_uid()
        self.study_uid = study_uid or "1.2.826.0.1.3680043.8.498.1"
        self.frame_uid = generate_uid()
        self.positions = [self.position(k) for k in range(self.volume.shape[0])]
        self.orientations = [self.orientation() for _ in range(self.volume.shape[0])]

    def position(self, k: float) -> np.ndarray:
        return self.origin + self.axes[:, 2] * self.spacing[2] * k

    def orientation(self) -> list:
        return list(self.axes[:, 0]) + list(self.axes[:, 1])

    def voxel_to_ras(self) -> np.ndarray:
        """The true 4x4 voxel-to-world map in RAS (x and y of LPS negated)."""
        m = np.eye(4)
        m[:3, :3] = self.axes @ np.diag(self.spacing)
        m[:3, 3] = self.origin
        return np.diag([-1.0, -1.0, 1.0, 1.0]) @ m

    def values(self) -> np.ndarray:
        """The true (rescaled) values, [k, j, i]."""
        return self.volume.astype(np.float64) * self.slope + self.intercept

    # -- writing ---------------------------------------------------------------

    def _base(self, sop_class) -> Dataset:
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = sop_class
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds = Dataset()
        ds.file_meta = meta
        ds.is_little_endian = True
        ds.is_implicit_VR = False
        ds.SOPClassUID = sop_class
        ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
        ds.PatientName = "Phantom^Test"
        ds.PatientID = "DBS0001"
        ds.StudyInstanceUID = self.study_uid
        ds.SeriesInstanceUID = self.uid
        ds.FrameOfReferenceUID = self.frame_uid
        ds.SeriesNumber = self.number
        ds.SeriesDescription = self.description
        ds.Modality = self.modality
        ds.StudyDate = "20260101"
        ds.SamplesPerPixel = 1
        ds.PhotometricInterpretation = "MONOCHROME2"
        ds.Rows, ds.Columns = self.volume.shape[1], self.volume.shape[2]
        ds.BitsAllocated = 16
        ds.BitsStored = 16
        ds.HighBit = 15
        ds.PixelRepresentation = 1 if self.volume.dtype.kind == "i" else 0
        return ds

    def write(self, folder, shuffle=False, prefix="IM", seed=0, extra=None) -> list:
        """One file per slice into `folder`; file names in a shuffled order
        when asked (so that only positions give the order). Returns the paths
        in slice order. `extra(ds, k)` may change a slice's data set."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        n = self.volume.shape[0]
        names = list(range(n))
        if shuffle:
            random.Random(seed).shuffle(names)
        sop = CT_IMAGE if self.modality == "CT" else MR_IMAGE
        paths = []
        dtype = "<i2" if self.volume.dtype.kind == "i" else "<u2"
        for k in range(n):
            ds = self._base(sop)
            ds.InstanceNumber = k + 1
            ds.ImagePositionPatient = [float(f"{v:.6f}") for v in self.positions[k]]
            ds.ImageOrientationPatient = [float(f"{v:.8f}") for v in self.orientations[k]]
            ds.PixelSpacing = [float(self.spacing[1]), float(self.spacing[0])]
            ds.SliceThickness = float(self.spacing[2])
            if self.slope != 1.0 or self.intercept != 0.0 or self.modality == "CT":
                ds.RescaleSlope = self.slope
                ds.RescaleIntercept = self.intercept
                ds.RescaleType = "HU" if self.modality == "CT" else "US"
            ds.PixelData = np.ascontiguousarray(self.volume[k]).astype(dtype).tobytes()
            if extra is not None:
                extra(ds, k)
            path = folder / f"{prefix}{names[k]:04d}.dcm"
            pydicom.dcmwrite(str(path), ds, write_like_original=False)
            paths.append(path)
        return paths

    def write_enhanced(self, path) -> Path:
        """One enhanced MR object with every slice as a frame, positions in
        the per-frame functional groups (frames in reversed order, so that
        the reader must sort them)."""
        ds = self._base(ENHANCED_MR_IMAGE)
        n = self.volume.shape[0]
        order = list(reversed(range(n)))
        ds.NumberOfFrames = n
        ds.InstanceNumber = 1
        shared = Dataset()
        plane = Dataset()
        plane.ImageOrientationPatient = [float(f"{v:.8f}") for v in self.orientation()]
        shared.PlaneOrientationSequence = Sequence([plane])
        measures = Dataset()
        measures.PixelSpacing = [float(self.spacing[1]), float(self.spacing[0])]
        measures.SliceThickness = float(self.spacing[2])
        shared.PixelMeasuresSequence = Sequence([measures])
        if self.slope != 1.0 or self.intercept != 0.0:
            transform = Dataset()
            transform.RescaleSlope = self.slope
            transform.RescaleIntercept = self.intercept
            transform.RescaleType = "US"
            shared.PixelValueTransformationSequence = Sequence([transform])
        ds.SharedFunctionalGroupsSequence = Sequence([shared])
        frames = []
        for k in order:
            item = Dataset()
            position = Dataset()
            position.ImagePositionPatient = [float(f"{v:.6f}") for v in self.positions[k]]
            item.PlanePositionSequence = Sequence([position])
            content = Dataset()
            content.InStackPositionNumber = k + 1
            content.StackID = "1"
            item.FrameContentSequence = Sequence([content])
            frames.append(item)
        ds.PerFrameFunctionalGroupsSequence = Sequence(frames)
        dtype = "<i2" if self.volume.dtype.kind == "i" else "<u2"
        ds.PixelData = np.ascontiguousarray(self.volume[order]).astype(dtype).tobytes()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        pydicom.dcmwrite(str(path), ds, write_like_original=False)
        return path


def random_volume(shape=(6, 7, 9), seed=1, low=-1000, high=2000) -> np.ndarray:
    """Distinct-looking int16 stored values, [k, j, i]."""
    rng = np.random.default_rng(seed)
    return rng.integers(low, high, size=shape).astype(np.int16)
