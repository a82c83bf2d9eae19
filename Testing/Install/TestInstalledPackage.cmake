# ctest driver (cmake -P): what a host application does with DBSPlan.
#  1. installs the build tree into a fresh prefix, then moves the prefix
#     (nothing may point into the build or source tree);
#  2. configures and builds Consumer/ (find_package(DBSPlan)) against it and
#     runs it: resources from the moved prefix, a catalogue lead, skull strip,
#     a fused image that is not blank;
#  3. imports the Python package from the moved prefix and runs its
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
file(STRINGS "${prefix}/lib/libvtkDBSCore.so" source_paths REGEX "${SOURCE_DIR}")
if (source_paths)
  message(FATAL_ERROR "TestInstalledPackage: libvtkDBSCore holds a source-tree path: ${source_paths}")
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
]] "${prefix}")
run("bin/dbsplan validate" ${env} "${prefix}/bin/dbsplan" validate
  "${prefix}/share/dbsplan/Resources/Cases/demo.json")
