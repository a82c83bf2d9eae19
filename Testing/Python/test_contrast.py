"""vtkDBSPowerLawContrast and vtkDBSHistogramEqualization: analytic values,
clamping, rounding, constant images, known histograms, monotonicity,
idempotence, masks, signed CT, float, CLAHE and bad input."""
import numpy as np
import pytest
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkCommand
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.util import vtkConstants

import dbsplan
from dbsplan.errors import ErrorCatcher


def image(values: np.ndarray, spacing=(1.0, 1.0, 1.0)) -> vtkImageData:
    """A vtkImageData from a [k, j, i] array (type kept)."""
    out = vtkImageData()
    out.SetDimensions(values.shape[2], values.shape[1], values.shape[0])
    out.SetSpacing(*spacing)
    array = numpy_to_vtk(np.ascontiguousarray(values).ravel(), deep=True)
    out.GetPointData().SetScalars(array)
    return out


def values(img: vtkImageData) -> np.ndarray:
    d = img.GetDimensions()
    return vtk_to_numpy(img.GetPointData().GetScalars()).reshape(d[2], d[1], d[0])


def run(filter_, *inputs):
    catcher = ErrorCatcher(filter_)
    for port, data in enumerate(inputs):
        filter_.SetInputData(port, data)
    filter_.Update()
    return filter_.GetOutput(), catcher.messages, catcher.warnings


# --- power law ---------------------------------------------------------------


def power(**properties):
    f = dbsplan.vtkDBSPowerLawContrast()
    for name, value in properties.items():
        getattr(f, "Set" + name)(value)
    return f


def test_power_law_matches_the_formula():
    x = np.linspace(0, 400, 5 * 6 * 7).reshape(5, 6, 7).astype(np.float32)
    out, errors, _ = run(power(Gamma=0.5, Scale=1.0), image(x))
    assert not errors
    expected = 0 + np.sqrt(x / 400.0) * 400.0
    assert values(out) == pytest.approx(expected, rel=1e-6, abs=1e-4)
    out, _, _ = run(power(Gamma=2.0, Scale=0.5, UseExplicitOutputRange=True, OutputMinimum=-1.0,
                          OutputMaximum=1.0), image(x))
    assert values(out) == pytest.approx(-1 + 0.5 * (x / 400) ** 2 * 2, rel=1e-6, abs=1e-6)


def test_power_law_window_and_clamping():
    x = np.array([[[-50, 0, 50, 100, 150]]], dtype=np.float64)
    clamped, _, _ = run(power(Gamma=1.0, UseExplicitWindow=True, WindowMinimum=0, WindowMaximum=100), image(x))
    assert values(clamped).ravel().tolist() == [0, 0, 50, 100, 100]
    open_, _, _ = run(power(Gamma=2.0, UseExplicitWindow=True, WindowMinimum=0, WindowMaximum=100,
                            ClampToWindow=False), image(x))
    # Outside the window the transform keeps going, sign-preserving and monotone.
    assert values(open_).ravel().tolist() == pytest.approx([-25, 0, 25, 100, 225])
    assert values(open_).dtype == np.float64


def test_power_law_integer_rounding_and_saturation():
    x = np.array([[[0, 1, 2, 3, 4, 200]]], dtype=np.uint8)
    # Window 0..4 onto 0..255 with gamma 1: 1 -> 63.75 rounds to 64 (truncation would give 63).
    f = power(Gamma=1.0, UseExplicitOutputRange=True, OutputMinimum=0.0, OutputMaximum=255.0,
              UseExplicitWindow=True, WindowMinimum=0.0, WindowMaximum=4.0, ClampToWindow=False)
    out, _, _ = run(f, image(x))
    got = values(out).ravel()
    assert values(out).dtype == np.uint8
    assert got.tolist() == [0, 64, 128, 191, 255, 255]  # 63.75 -> 64, 191.25 -> 191, saturated
    f.SetOutputScalarType(vtkConstants.VTK_SHORT)
    f.SetOutputMinimum(-10.0)
    f.SetOutputMaximum(-5.0)
    out, _, _ = run(f, image(x))
    assert values(out).ravel().tolist() == [-10, -9, -8, -6, -5, 240]  # -8.75 -> -9, -6.25 -> -6


def test_power_law_constant_image_and_bad_parameters():
    flat = np.full((3, 3, 3), 77, dtype=np.int16)
    out, errors, _ = run(power(Gamma=0.3), image(flat))
    assert not errors and (values(out) == 77).all()
    f = power(Gamma=-2.0)
    assert f.GetGamma() > 0  # clamped, never zero or negative
    _, errors, _ = run(power(UseExplicitWindow=True, WindowMinimum=5.0, WindowMaximum=1.0), image(flat))
    assert errors and "WindowMinimum <= WindowMaximum" in errors[-1]
    _, errors, _ = run(power(OutputScalarType=999), image(flat))
    assert errors and "999" in errors[-1]


# --- histogram equalization -------------------------------------------------


def equalize(**properties):
    f = dbsplan.vtkDBSHistogramEqualization()
    for name, value in properties.items():
        getattr(f, "Set" + name)(value)
    return f


def test_equalized_cdf_is_near_uniform_on_a_known_histogram():
    rng = np.random.default_rng(4)
    # A narrow, skewed histogram (an MRI squeezed into a band).
    x = np.clip(rng.gamma(2.0, 6.0, size=(4, 64, 64)) + 90, 0, 255).astype(np.uint8)
    out, errors, _ = run(equalize(Mode=1), image(x))
    assert not errors
    y = values(out).ravel().astype(float)
    # Empirical CDF of the output against the uniform CDF on 0..255.
    levels = np.arange(256)
    cdf = np.searchsorted(np.sort(y), levels, side="right") / y.size
    occupied = np.unique(y)
    assert np.abs(cdf[occupied.astype(int)] - (occupied + 1) / 256).max() < 0.03
    assert y.min() >= 0 and y.max() == 255


def test_equalization_is_monotone_idempotent_and_per_slice():
    rng = np.random.default_rng(5)
    x = rng.integers(0, 4000, size=(6, 32, 32)).astype(np.uint16)
    x[2] = 1234  # a constant slice
    f = equalize(NumberOfLevels=1024)
    once, _, _ = run(f, image(x))
    y = values(once)
    assert y.dtype == np.uint16
    order = np.argsort(x[0].ravel(), kind="stable")
    assert (np.diff(y[0].ravel()[order].astype(int)) >= 0).all()  # monotone
    assert (y[2] == 1234).all()  # constant slice maps to itself
    twice, _, _ = run(equalize(NumberOfLevels=1024), image(y))
    assert (values(twice) == y).all()  # idempotent
    # Per slice: every non-constant slice reaches the top level by itself.
    assert all(y[k].max() == 1023 for k in (0, 1, 3, 4, 5))


def test_background_threshold_and_mask_keep_air_out():
    rng = np.random.default_rng(6)
    x = np.full((3, 40, 40), -1000, dtype=np.int16)  # CT air
    x[:, 10:30, 10:30] = rng.integers(0, 80, size=(3, 20, 20))  # soft tissue in HU
    with_air, _, _ = run(equalize(Mode=1, NumberOfLevels=4096), image(x))
    without_air, _, _ = run(equalize(Mode=1, NumberOfLevels=4096, UseBackgroundThreshold=True,
                                     BackgroundThreshold=-500.0), image(x))
    tissue = (slice(None), slice(10, 30), slice(10, 30))
    spread_with = np.ptp(values(with_air)[tissue])
    spread_without = np.ptp(values(without_air)[tissue])
    assert spread_without > 3 * spread_with  # air no longer eats the range
    assert (values(without_air)[:, :5, :5] == 0).all()  # air maps to 0
    mask = np.zeros_like(x, dtype=np.uint8)
    mask[tissue] = 1
    masked, _, _ = run(equalize(Mode=1, NumberOfLevels=4096), image(x), image(mask))
    assert (values(masked) == values(without_air)).all()


def test_float_input_is_binned_and_nan_stays_nan():
    rng = np.random.default_rng(7)
    x = rng.normal(size=(2, 50, 50)).astype(np.float32)
    x[0, 0, 0] = np.nan
    out, errors, _ = run(equalize(Mode=1, NumberOfLevels=100, NumberOfBins=500), image(x))
    y = values(out)
    assert not errors and y.dtype == np.float32
    assert np.isnan(y[0, 0, 0]) and np.nanmin(y) >= 0 and np.nanmax(y) == 99


def test_clahe_runs_on_8_and_16_bit_and_warns_about_masks():
    rng = np.random.default_rng(8)
    x8 = rng.integers(100, 140, size=(3, 64, 64)).astype(np.uint8)
    out, errors, warnings = run(equalize(Mode=2, ClipLimit=3.0, TileGridSize=4), image(x8))
    y = values(out)
    assert not errors and y.dtype == np.uint8 and np.ptp(y) > 3 * np.ptp(x8)
    x16 = (x8.astype(np.int16) * 20 - 1000)
    out, errors, warnings = run(equalize(Mode=2, NumberOfLevels=4096, UseBackgroundThreshold=True), image(x16))
    y = values(out)
    assert not errors and y.min() >= 0 and y.max() <= 4095 and np.ptp(y) > 1000
    assert warnings and "ignored" in warnings[-1]


def test_equalization_bad_input():
    x = np.zeros((2, 4, 4), dtype=np.uint8)
    wrong = np.zeros((2, 4, 5), dtype=np.uint8)
    _, errors, _ = run(equalize(), image(x), image(wrong))
    assert errors and "extent" in errors[-1]
    f = equalize(NumberOfLevels=1)
    assert f.GetNumberOfLevels() == 2  # clamped
