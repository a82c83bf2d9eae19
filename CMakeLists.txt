# DBSPlan: VTK modules for deep brain stimulation planning.
cmake_minimum_required(VERSION 3.16)
project(DBSPlan VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if (NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif ()
set(BUILD_SHARED_LIBS ON)

include(GNUInstallDirs)
option(DBSPLAN_BUILD_TESTING "Build the C++ tests and register all tests with ctest" ON)

# Python wrapping works only with the interpreter that VTK itself was wrapped
# for; on Debian 12 that is /usr/bin/python3 (the launcher passes it).
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)

find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonExecutionModel CommonMath CommonTransforms
  CommonSystem ImagingCore ImagingMorphological IOImage IOXML RenderingCore RenderingOpenGL2 jsoncpp
  RenderingVolume RenderingVolumeOpenGL2 RenderingImage FiltersSources FiltersCore
  FiltersGeneral InteractionStyle InteractionWidgets RenderingFreeType TestingRendering
  WrappingPythonCore)
find_package(CGAL 5.5 REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc)
find_package(glm REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# Where the wrapped package lands in the build tree: build/lib/python3/dist-packages/dbsplan
set(DBSPLAN_PYTHON_DESTINATION "${CMAKE_INSTALL_LIBDIR}/python3/dist-packages")

# The installed modules: Modules/* (Core, IO, Filters, Meshing, Field,
# Rendering) and Widgets. Test-only classes are a module of their own in
# Testing/Support, built with the tests and never installed.
file(GLOB dbs_module_files CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/Modules/*/vtk.module"
  "${CMAKE_CURRENT_SOURCE_DIR}/Widgets/vtk.module")

vtk_module_scan(
  MODULE_FILES      ${dbs_module_files}
  PROVIDES_MODULES  dbs_modules
  WANT_BY_DEFAULT   ON
  ENABLE_TESTS      OFF)

# Debian's VTK insists on relative destinations here.
vtk_module_build(
  MODULES             ${dbs_modules}
  INSTALL_EXPORT      DBSPlan
  PACKAGE             DBSPlan
  VERSION             "${PROJECT_VERSION}"
  SOVERSION           "0"
  CMAKE_DESTINATION   "${CMAKE_INSTALL_LIBDIR}/cmake/dbsplan"
  LIBRARY_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  RUNTIME_DESTINATION "${CMAKE_INSTALL_BINDIR}"
  ARCHIVE_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  HEADERS_DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/dbsplan"
  ENABLE_WRAPPING     ON)

vtk_module_wrap_python(
  MODULES             ${dbs_modules}
  TARGET              DBSPlan::Python
  WRAPPED_MODULES     dbs_wrapped_modules
  INSTALL_EXPORT      DBSPlanPython
  PYTHON_PACKAGE      "dbsplan"
  MODULE_DESTINATION  "${DBSPLAN_PYTHON_DESTINATION}"
  CMAKE_DESTINATION   "${CMAKE_INSTALL_LIBDIR}/cmake/dbsplan"
  LIBRARY_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  BUILD_STATIC        OFF)

# The pure-Python half of the package (CLI, case logic) is copied next to the
# wrapped extension modules so that `import dbsplan` finds both.
add_subdirectory(Logic/Python)
add_subdirectory(Resources)

if (DBSPLAN_BUILD_TESTING)
  enable_testing()
  add_subdirectory(Testing)
endif ()
