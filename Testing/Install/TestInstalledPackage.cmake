# ctest driver (cmake -P): what a host application does with DBSPlan.
#  1. installs the build tree into a fresh prefix, then moves the prefix
#     (nothing may point into the build or source tree);
#  2. configures and builds Consumer/ (find_package(DBSPlan)) against it and
#     runs it: resources from the moved prefix, a catalogue lead, skull strip,
#     a fused image that is not blank;
#  3. imports the Python package from the moved prefix (catalogue, and the
#     fused mapper in a default multisampled window) and runs its
#     bin/dbsplan.
# Inputs: -DBUILD_DIR= -DSOURCE_DIR= -DWORK_DIR= -DPYTHON=
foreach (var BUILD_DIR SOURCE_DIR WORK_DIR PYTHON)
  if (NOT ${var})
    message(FATAL_ERROR "TestInstalledPackage: ${var} is not set")
  endif ()
endforeach ()

function (run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "${what}:\n${out}${err}")
  if (NOT rc EQUAL 0)
    message(FATAL_ERROR "TestInstalledPackage: ${what} failed (exit ${rc})")
  endif ()
  set(run_output "${out}${err}" PARENT_SCOPE)
endfunction ()

file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
set(installed "${WORK_DIR}/installed")
set(prefix "${WORK_DIR}/moved-prefix")

run("install" "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${installed}")
file(RENAME "${installed}" "${prefix}")

# What the prefix must and must not hold.
foreach (path
    lib/cmake/dbsplan/DBSPlanConfig.cmake
    lib/cmake/dbsplan/DBSPlanConfigVersion.cmake
    lib/libvtkDBSCore.so lib/libvtkDBSCore.so.0
    include/dbsplan/vtkDBSLead.h
    share/dbsplan/Resources/Electrodes/Medtronic3389.json
    bin/dbsplan)
  if (NOT EXISTS "${prefix}/${path}")
    message(FATAL_ERROR "TestInstalledPackage: the prefix lacks ${path}")
  endif ()
endforeach ()
file(GLOB_RECURSE private_headers "${prefix}/include/dbsplan/dbs*.h")
foreach (header IN LISTS private_headers)
  get_filename_component(name "${header}" NAME)
  if (NOT name STREQUAL "dbsAtomicFile.h") # public C++ helper of DBS::IO
    message(FATAL_ERROR "TestInstalledPackage: private header installed: ${header}")
  endif ()
endforeach ()
file(GLOB testing_support "${prefix}/lib/*TestingSupport*")
if (testing_support)
  message(FATAL_ERROR "TestInstalledPackage: test-only library installed: ${testing_support}")
endif ()
# No path to the source tree's resources is compiled in (vtkErrorMacro's
# __FILE__ strings name source files; they are not looked up).
file(STRINGS "${prefix}/lib/libvtkDBSCore.so" source_paths REGEX "${SOURCE_DIR}/Resources")
if (source_paths)
  message(FATAL_ERROR "TestInstalledPackage: libvtkDBSCore holds a path into the source Resources: ${source_paths}")
endif ()

# A C++ host outside the tree.
set(env "${CMAKE_COMMAND}" -E env --unset=DBSPLAN_RESOURCE_DIR --unset=PYTHONPATH)
run("configure the consumer" "${CMAKE_COMMAND}" -S "${CMAKE_CURRENT_LIST_DIR}/Consumer"
  -B "${WORK_DIR}/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release "-DCMAKE_PREFIX_PATH=${prefix}")
run("build the consumer" "${CMAKE_COMMAND}" --build "${WORK_DIR}/consumer")
run("run the consumer" ${env} "${WORK_DIR}/consumer/consumer" "${prefix}"
  "${WORK_DIR}/consumer.png")

# Python from the prefix, the source tree out of reach of every rule.
set(python_dir "${prefix}/lib/python3/dist-packages")
run("python from the prefix" ${env} "PYTHONPATH=${python_dir}" "${PYTHON}" -c [[
import sys
import dbsplan
from dbsplan import resources
prefix = sys.argv[1]
folder = str(resources.resource_dir())
assert folder.startswith(prefix), f"resources {folder} outside the prefix {prefix}"
lead = dbsplan.vtkDBSLead()
assert lead.SetModelName("Medtronic 3389"), "catalogue model not found"
print("python: resources", folder, "contacts", lead.GetNumberOfContacts())

# The fused mapper in a default (multisampled) window, from Python.
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401
import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401
from vtkmodules.vtkCommonDataModel import vtkPiecewiseFunction
from vtkmodules.vtkRenderingCore import (vtkColorTransferFunction, vtkRenderWindow, vtkRenderer,
                                         vtkVolume, vtkVolumeProperty)
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkUnsignedCharArray
phantom = dbsplan.vtkDBSHeadPhantomSource()
phantom.SetDimensions(64, 64, 64)
phantom.SetSpacing(3.0, 3.0, 3.0)
phantom.Update(dbsplan.vtkDBSHeadPhantomSource.MRIPort)
mri = phantom.GetOutput(dbsplan.vtkDBSHeadPhantomSource.MRIPort)
low, high = mri.GetScalarRange()
colour = vtkColorTransferFunction()
colour.AddRGBPoint(low, 0, 0, 0)
colour.AddRGBPoint(high, 1.0, 0.9, 0.8)
opacity = vtkPiecewiseFunction()
opacity.AddPoint(low, 0.0)
opacity.AddPoint(low + 0.3 * (high - low), 0.0)
opacity.AddPoint(high, 0.6)
prop = vtkVolumeProperty()
prop.SetColor(colour)
prop.SetScalarOpacity(opacity)
mapper = dbsplan.vtkDBSMultiVolumeMapper()
mapper.SetMRIInputData(mri)
volume = vtkVolume()
volume.SetMapper(mapper)
volume.SetProperty(prop)
renderer = vtkRenderer()
renderer.AddVolume(volume)
renderer.ResetCamera()
window = vtkRenderWindow()  # default multisampling
window.SetSize(200, 200)
window.SetOffScreenRendering(1)
window.AddRenderer(renderer)
window.Render()
pixels = vtkUnsignedCharArray()
window.GetRGBACharPixelData(0, 0, 199, 199, 0, pixels)
rgb = vtk_to_numpy(pixels).reshape(-1, 4)[:, :3].astype(int)
lit = int((rgb.sum(axis=1) > 30).sum())
print("python: fused image", lit, "of", len(rgb), "pixels lit,", window.GetMultiSamples(), "samples asked")
assert mapper.GetLastRenderSucceeded() and lit > len(rgb) // 20, "the fused image is blank"
]] "${prefix}")
run("bin/dbsplan validate" ${env} "${prefix}/bin/dbsplan" validate
  "${prefix}/share/dbsplan/Resources/Cases/demo.json")
