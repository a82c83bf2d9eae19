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
# ASan + UBSan build (./dbsplan test --sanitize, build-sanitize/): Testing/Sanitizers.
option(DBSPLAN_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if (DBSPLAN_SANITIZE)
  include("${CMAKE_CURRENT_SOURCE_DIR}/Testing/Sanitizers/Sanitizers.cmake")
endif ()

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
# vtkDICOM (Debian libvtk-dicom-dev, built with GDCM): DICOM series in DBS::IO.
find_package(DICOM 0.8 REQUIRED)

# Where the wrapped package lands in the build tree: build/lib/python3/dist-packages/dbsplan
set(DBSPLAN_PYTHON_DESTINATION "${CMAKE_INSTALL_LIBDIR}/python3/dist-packages")

set(DBSPLAN_CMAKE_DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/dbsplan")

# Resources are found relative to the vtkDBSCore library (vtkDBSResources):
# <libdir>/<this relative path> is <datadir>/dbsplan/Resources once installed.
# The build tree mirrors that layout with a link to the source Resources, so
# the same rule serves the build tree, an installed prefix and a moved one.
set(DBSPLAN_RESOURCE_DESTINATION "${CMAKE_INSTALL_DATADIR}/dbsplan/Resources")
file(RELATIVE_PATH DBSPLAN_RESOURCES_FROM_LIBDIR
  "/${CMAKE_INSTALL_LIBDIR}" "/${DBSPLAN_RESOURCE_DESTINATION}")
get_filename_component(dbs_build_resource_parent
  "${CMAKE_BINARY_DIR}/${DBSPLAN_RESOURCE_DESTINATION}" DIRECTORY)
file(MAKE_DIRECTORY "${dbs_build_resource_parent}")
file(CREATE_LINK "${CMAKE_SOURCE_DIR}/Resources" "${CMAKE_BINARY_DIR}/${DBSPLAN_RESOURCE_DESTINATION}"
  SYMBOLIC)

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

# Installed libraries find each other in their own folder, wherever the
# prefix is moved ($ORIGIN); the Python extension modules get theirs below.
set(CMAKE_INSTALL_RPATH "$ORIGIN")

# Debian's VTK insists on relative destinations here.
vtk_module_build(
  MODULES             ${dbs_modules}
  INSTALL_EXPORT      DBSPlan
  PACKAGE             DBSPlan
  VERSION             "${PROJECT_VERSION}"
  CMAKE_DESTINATION   "${DBSPLAN_CMAKE_DESTINATION}"
  LIBRARY_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  RUNTIME_DESTINATION "${CMAKE_INSTALL_BINDIR}"
  ARCHIVE_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  HEADERS_DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/dbsplan"
  ENABLE_WRAPPING     ON)
# vtk_module_build ignores SOVERSION "0" (a false value in CMake), which left
# the full version as SONAME: libvtkDBSCore.so.0 is the SONAME, with its link.
foreach (module IN LISTS dbs_modules)
  vtk_module_set_properties(${module} SOVERSION "${PROJECT_VERSION_MAJOR}")
endforeach ()

vtk_module_wrap_python(
  MODULES             ${dbs_modules}
  TARGET              DBSPlan::Python
  WRAPPED_MODULES     dbs_wrapped_modules
  INSTALL_EXPORT      DBSPlanPython
  PYTHON_PACKAGE      "dbsplan"
  MODULE_DESTINATION  "${DBSPLAN_PYTHON_DESTINATION}"
  CMAKE_DESTINATION   "${DBSPLAN_CMAKE_DESTINATION}"
  LIBRARY_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  BUILD_STATIC        OFF)

# The extension modules (lib/python3/dist-packages/dbsplan/vtkDBS*.so) load
# the libraries from lib/, relative to themselves.
file(RELATIVE_PATH dbs_libdir_from_python
  "/${DBSPLAN_PYTHON_DESTINATION}/dbsplan" "/${CMAKE_INSTALL_LIBDIR}")
foreach (module IN LISTS dbs_wrapped_modules)
  get_property(library_name TARGET "${module}" PROPERTY "INTERFACE_vtk_module_library_name")
  set_target_properties("${library_name}Python" PROPERTIES
    INSTALL_RPATH "$ORIGIN/${dbs_libdir_from_python}")
endforeach ()

# find_package(DBSPlan) for host applications (Documentation/HostApplications.md):
# DBSPlanConfig.cmake finds the VTK components our public headers use and
# includes the module targets (DBS::Core, DBS::IO, …) and their VTK module
# properties; no third-party type appears in a public header, so nothing else
# is needed.
include(CMakePackageConfigHelpers)
set(dbs_public_vtk_components
  CommonCore CommonDataModel CommonExecutionModel CommonMath CommonTransforms IOCore
  RenderingCore RenderingVolume RenderingOpenGL2 RenderingVolumeOpenGL2 InteractionWidgets)
set(dbs_module_list "")
foreach (module IN LISTS dbs_modules)
  string(APPEND dbs_module_list " ${module}")
endforeach ()
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/DBSPlanConfig.cmake.in" [==[
# DBSPlan: VTK modules for deep brain stimulation planning.
#   find_package(DBSPlan REQUIRED)
#   target_link_libraries(app PRIVATE DBS::Core DBS::Rendering ...)
#   vtk_module_autoinit(TARGETS app MODULES DBS::Rendering VTK::RenderingOpenGL2 ...)
@PACKAGE_INIT@
include(CMakeFindDependencyMacro)
find_dependency(VTK 9.1 COMPONENTS @dbs_public_vtk_components@)
include("${CMAKE_CURRENT_LIST_DIR}/DBSPlan-targets.cmake")
include("${CMAKE_CURRENT_LIST_DIR}/DBSPlan-vtk-module-properties.cmake")
set(DBSPlan_MODULES@dbs_module_list@)
set_and_check(DBSPlan_RESOURCE_DIR "@PACKAGE_DBSPLAN_RESOURCE_DESTINATION@")
set_and_check(DBSPlan_PYTHON_DIR "@PACKAGE_DBSPLAN_PYTHON_DESTINATION@")
check_required_components(DBSPlan)
]==])
configure_package_config_file(
  "${CMAKE_CURRENT_BINARY_DIR}/DBSPlanConfig.cmake.in"
  "${CMAKE_CURRENT_BINARY_DIR}/DBSPlanConfig.cmake"
  INSTALL_DESTINATION "${DBSPLAN_CMAKE_DESTINATION}"
  PATH_VARS DBSPLAN_RESOURCE_DESTINATION DBSPLAN_PYTHON_DESTINATION)
write_basic_package_version_file(
  "${CMAKE_CURRENT_BINARY_DIR}/DBSPlanConfigVersion.cmake"
  VERSION "${PROJECT_VERSION}"
  COMPATIBILITY SameMinorVersion)
install(FILES
  "${CMAKE_CURRENT_BINARY_DIR}/DBSPlanConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/DBSPlanConfigVersion.cmake"
  DESTINATION "${DBSPLAN_CMAKE_DESTINATION}"
  COMPONENT development)

# The pure-Python half of the package (CLI, case logic) is copied next to the
# wrapped extension modules so that `import dbsplan` finds both.
add_subdirectory(Logic/Python)
add_subdirectory(Resources)

if (DBSPLAN_BUILD_TESTING)
  enable_testing()
  add_subdirectory(Testing)
endif ()
