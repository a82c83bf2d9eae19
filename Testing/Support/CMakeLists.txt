# Test-only VTK classes (Classes/): the closed-form potentials and the
# structured tetrahedral meshes that the field solver's tests and benchmarks
# compare against. Testing/CMakeLists.txt adds this folder with
# EXCLUDE_FROM_ALL, so `cmake --install` never installs them; the C++ tests
# that link the library and the `dbs_testing_support` target there (for the
# Python wrapping, dbsplan.vtkDBSTestingSupport in the build tree only) make
# the build produce them.
vtk_module_scan(
  MODULE_FILES      "${CMAKE_CURRENT_SOURCE_DIR}/Classes/vtk.module"
  PROVIDES_MODULES  dbs_testing_modules
  WANT_BY_DEFAULT   ON
  ENABLE_TESTS      OFF)

vtk_module_build(
  MODULES             ${dbs_testing_modules}
  PACKAGE             DBSPlanTesting
  INSTALL_HEADERS     OFF
  LIBRARY_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  RUNTIME_DESTINATION "${CMAKE_INSTALL_BINDIR}"
  ARCHIVE_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  CMAKE_DESTINATION   "${CMAKE_INSTALL_LIBDIR}/cmake/dbsplan-testing"
  ENABLE_WRAPPING     ON)

vtk_module_wrap_python(
  MODULES             ${dbs_testing_modules}
  TARGET              DBSPlanTesting::TestingPython
  PYTHON_PACKAGE      "dbsplan"
  MODULE_DESTINATION  "${DBSPLAN_PYTHON_DESTINATION}"
  CMAKE_DESTINATION   "${CMAKE_INSTALL_LIBDIR}/cmake/dbsplan-testing"
  LIBRARY_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  INSTALL_HEADERS     OFF
  BUILD_STATIC        OFF)
