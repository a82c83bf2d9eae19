set(classes
  vtkDBSTetraMesher)

# CGAL is header-only and slow to compile: all of it lives behind a plain C++
# interface (dbsMesh3.h), so that editing the VTK classes never recompiles
# CGAL. The sequential instantiation is dbsMesh3.cxx; with TBB (Debian's
# libtbb-dev) the parallel one is a second translation unit,
# dbsMesh3Parallel.cxx, so that neither compilation holds two copies of
# Mesh_3 in memory.
find_package(TBB QUIET)
set(sources dbsMesh3.cxx)
if(TBB_FOUND)
  include("${CGAL_DIR}/CGAL_TBB_support.cmake")
  list(APPEND sources dbsMesh3Parallel.cxx)
  message(STATUS "DBS::Meshing: parallel meshing with TBB ${TBB_VERSION}")
else()
  message(STATUS "DBS::Meshing: TBB not found, sequential meshing only")
endif()

# g++ collects its garbage only once its heap has grown by ggc-min-expand
# percent since the last collection (default 100 % on machines with 1 GB or
# more, heap at least 128 MB). Collecting at 5 % (64 MB) lowers the peak
# memory of each of these two files from 3.4-3.5 GB to 2.7 GB and doubles its
# compile time (48 s -> 102 s on a quiet 2-core machine; Meshing.md).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(${sources} PROPERTIES
    COMPILE_OPTIONS "--param=ggc-min-expand=5;--param=ggc-min-heapsize=65536")
endif()
# Sanitizer build: these two files are CGAL's Mesh_3 instantiated (third-party
# templates). They keep AddressSanitizer but not UBSan, whose checks on every
# arithmetic operation of those templates made them the longest compiles of
# the build and slowed the meshing tests; UBSan stays on everywhere else,
# vtkDBSTetraMesher.cxx (the callbacks CGAL calls) included.
# (Testing/Sanitizers/README.md, Documentation/Reliability.md.)
if(DBSPLAN_SANITIZE)
  set_property(SOURCE ${sources} APPEND PROPERTY
    COMPILE_OPTIONS "-fno-sanitize=undefined;-fno-sanitize=float-cast-overflow")
endif()

vtk_module_add_module(DBS::Meshing
  CLASSES ${classes}
  SOURCES ${sources}
  PRIVATE_HEADERS dbsMesh3.h dbsMesh3Generate.h)

vtk_module_link(DBS::Meshing PRIVATE CGAL::CGAL glm::glm)
if(TBB_FOUND)
  # CGAL_LINKED_WITH_TBB for both translation units, so that CGAL's classes
  # have one definition in the library.
  vtk_module_link(DBS::Meshing PRIVATE CGAL::TBB_support)
  vtk_module_definitions(DBS::Meshing PRIVATE DBS_MESH3_PARALLEL)
endif()
