# ctest labels: unit (C++), python (pytest), render (image baselines), bench.
set(dbs_python_path "${CMAKE_BINARY_DIR}/${DBSPLAN_PYTHON_DESTINATION}")
set(dbs_test_temp "${CMAKE_BINARY_DIR}/Testing/Temporary")
file(MAKE_DIRECTORY "${dbs_test_temp}")

# Test-only classes (DBS::TestingSupport): excluded from "all" and from install.
add_subdirectory(Support EXCLUDE_FROM_ALL)
# Built with everything else although its folder is excluded from "all"
# (the target lives here: "all" ignores targets of excluded folders).
add_custom_target(dbs_testing_support ALL)
add_dependencies(dbs_testing_support vtkDBSTestingSupportPython)

# --- C++ tests -------------------------------------------------------------
set(dbs_cxx_tests
  TestAnisotropicDiffusion
  TestHeadPhantomSource
  TestImageIO
  TestElectrodeModel
  TestFieldSolver
  TestFieldLinearSolvers
  TestLeadGeometry
  TestLeadSource
  TestLeadVoxelizer
  TestMalformedInputs
  TestSkullStrip
  TestTetraMesherAbort)
foreach (test IN LISTS dbs_cxx_tests)
  add_executable(${test} Cxx/${test}.cxx)
  target_link_libraries(${test} PRIVATE DBS::Core DBS::IO DBS::Rendering DBS::Filters DBS::Field DBS::Meshing DBS::TestingSupport
    VTK::CommonCore VTK::CommonDataModel VTK::CommonMath VTK::FiltersCore VTK::IOImage VTK::vtksys)
  target_include_directories(${test} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/Cxx")
  add_test(NAME ${test} COMMAND ${test} "${dbs_test_temp}")
  set_tests_properties(${test} PROPERTIES LABELS unit)
  if (DBSPLAN_SANITIZE AND test IN_LIST DBSPLAN_SANITIZER_MPI_TESTS)
    set_tests_properties(${test} PROPERTIES ENVIRONMENT "${DBSPLAN_SANITIZER_MPI_ENV}")
  elseif (DBSPLAN_SANITIZE AND test IN_LIST DBSPLAN_SANITIZER_SLOW_UNWIND_TESTS)
    set_tests_properties(${test} PROPERTIES ENVIRONMENT "${DBSPLAN_SANITIZER_SLOW_UNWIND_ENV}")
  elseif (DBSPLAN_SANITIZE)
    set_tests_properties(${test} PROPERTIES ENVIRONMENT "${DBSPLAN_SANITIZER_ENV}")
  endif ()
endforeach ()

# The DICOM reader's test writes its series with vtkDICOM's own writer.
add_executable(TestDICOMSeriesReader Cxx/TestDICOMSeriesReader.cxx)
target_link_libraries(TestDICOMSeriesReader PRIVATE DBS::IO VTK::DICOM VTK::CommonCore
  VTK::CommonDataModel VTK::CommonMath VTK::CommonTransforms VTK::vtksys)
target_include_directories(TestDICOMSeriesReader PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/Cxx")
add_test(NAME TestDICOMSeriesReader COMMAND TestDICOMSeriesReader "${dbs_test_temp}")
set_tests_properties(TestDICOMSeriesReader PROPERTIES LABELS unit)
if (DBSPLAN_SANITIZE)
  set_tests_properties(TestDICOMSeriesReader PROPERTIES ENVIRONMENT "${DBSPLAN_SANITIZER_ENV}")
endif ()

# The PETSc linear solver on 2 MPI ranks (the test's "petsc" part only).
find_program(DBS_MPIEXEC NAMES mpiexec mpirun)
if (DBS_MPIEXEC)
  add_test(NAME TestFieldLinearSolvers.mpi2
    COMMAND "${DBS_MPIEXEC}" -n 2 $<TARGET_FILE:TestFieldLinearSolvers> "${dbs_test_temp}" petsc)
  set_tests_properties(TestFieldLinearSolvers.mpi2 PROPERTIES LABELS unit
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1;OMPI_MCA_hwloc_base_binding_policy=none")
  if (DBSPLAN_SANITIZE)
    set_property(TEST TestFieldLinearSolvers.mpi2 APPEND PROPERTY ENVIRONMENT ${DBSPLAN_SANITIZER_MPI_ENV})
  endif ()
endif ()

# --- Python tests (pytest through the interpreter VTK was wrapped for) -----
set(dbs_python_env
  "PYTHONPATH=${dbs_python_path}"
  "PYTHONDONTWRITEBYTECODE=1"
  "DBSPLAN_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
  "DBSPLAN_BASELINE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/Baseline"
  "DBSPLAN_TEMP_DIR=${dbs_test_temp}")
set(dbs_python_timeout 600)
if (DBSPLAN_SANITIZE)
  # The uninstrumented interpreter gets the sanitizer runtimes preloaded.
  list(APPEND dbs_python_env ${DBSPLAN_SANITIZER_PYTHON_ENV} "DBSPLAN_SANITIZE=1")
  # Instrumented meshing and solves run 4-5x slower (py.test_meshing_case
  # 232 s -> 1064 s at load 4-7; py.test_meshing passed 1200 s).
  set(dbs_python_timeout 2400)
  # A sanitizer that halts the process writes its report to file descriptor
  # 2, which pytest's default (fd) capture swallows: ctest then shows a bare
  # failure. Capture at the sys level instead, so the report reaches ctest.
  set(dbs_pytest_capture --capture=sys)
endif ()

file(GLOB dbs_python_tests CONFIGURE_DEPENDS
  RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}/Python"
  "${CMAKE_CURRENT_SOURCE_DIR}/Python/test_*.py")
foreach (file IN LISTS dbs_python_tests)
  get_filename_component(name "${file}" NAME_WE)
  # Render tests run one at a time: under llvmpipe each uses every core,
  # and two GL contexts rendering large volumes at once only compete.
  set(serial FALSE)
  if (name MATCHES "^test_render_")
    set(label render)
    set(serial TRUE)
  else ()
    set(label python)
  endif ()
  add_test(NAME "py.${name}"
    COMMAND "${Python3_EXECUTABLE}" -m pytest -q -p no:cacheprovider ${dbs_pytest_capture}
            "${CMAKE_CURRENT_SOURCE_DIR}/Python/${file}")
  set_tests_properties("py.${name}" PROPERTIES
    LABELS ${label}
    RUN_SERIAL ${serial}
    ENVIRONMENT "${dbs_python_env}"
    TIMEOUT ${dbs_python_timeout})
endforeach ()

# --- Benchmarks: registered, never run by `./dbsplan test` ----------------
file(GLOB dbs_benchmarks CONFIGURE_DEPENDS
  RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}/Benchmarks"
  "${CMAKE_CURRENT_SOURCE_DIR}/Benchmarks/bench_*.py")
foreach (file IN LISTS dbs_benchmarks)
  get_filename_component(name "${file}" NAME_WE)
  add_test(NAME "bench.${name}"
    COMMAND "${Python3_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/Benchmarks/${file}")
  set_tests_properties("bench.${name}" PROPERTIES
    LABELS bench ENVIRONMENT "${dbs_python_env}" TIMEOUT 3600)
endforeach ()

# --- The installed package, used as a host application would --------------
add_test(NAME install.package
  COMMAND "${CMAKE_COMMAND}"
    "-DBUILD_DIR=${CMAKE_BINARY_DIR}" "-DSOURCE_DIR=${CMAKE_SOURCE_DIR}"
    "-DWORK_DIR=${dbs_test_temp}/install" "-DPYTHON=${Python3_EXECUTABLE}"
    -P "${CMAKE_CURRENT_SOURCE_DIR}/Install/TestInstalledPackage.cmake")
set_tests_properties(install.package PROPERTIES LABELS unit TIMEOUT 900)
if (DBSPLAN_SANITIZE)
  set_tests_properties(install.package PROPERTIES ENVIRONMENT "${DBSPLAN_SANITIZER_PYTHON_ENV}")
endif ()
