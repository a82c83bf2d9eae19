set(classes
  vtkDBSFieldResampler
  vtkDBSFieldSolver
  vtkDBSParametricFieldSource)

# The linear-solver interface and its back ends stay private: no Eigen, hypre
# or PETSc type appears in a wrapped header. dbsTetraBasis.h (private,
# header-only): the barycentric coordinates and P1 / P2 basis that the solver
# and the resampler share.
set(sources dbsFieldLinearSolver.cxx)
set(private_headers dbsFieldLinearSolver.h dbsTetraBasis.h)

# Optional linear-solver back ends (Documentation/Field.md, "Linear solver"):
# hypre BoomerAMG in this process, and PETSc KSP on MPI ranks. Both need MPI.
# AUTO builds each one that is found; ON makes a missing one an error; OFF
# leaves it out (vtkDBSFieldSolver then says so when it is asked for).
set(DBSPLAN_WITH_HYPRE AUTO CACHE STRING "hypre BoomerAMG linear solver (AUTO, ON, OFF)")
set(DBSPLAN_WITH_PETSC AUTO CACHE STRING "PETSc linear solver on MPI ranks (AUTO, ON, OFF)")
set_property(CACHE DBSPLAN_WITH_HYPRE PROPERTY STRINGS AUTO ON OFF)
set_property(CACHE DBSPLAN_WITH_PETSC PROPERTY STRINGS AUTO ON OFF)

set(dbs_field_links "")
set(dbs_field_definitions "")
if (NOT DBSPLAN_WITH_HYPRE STREQUAL "OFF" OR NOT DBSPLAN_WITH_PETSC STREQUAL "OFF")
  find_package(MPI COMPONENTS C QUIET)
endif ()

if (NOT DBSPLAN_WITH_HYPRE STREQUAL "OFF")
  # hypre installs no CMake or pkg-config file on Debian (libhypre-dev).
  find_path(HYPRE_INCLUDE_DIR HYPRE.h PATH_SUFFIXES hypre)
  find_library(HYPRE_LIBRARY HYPRE)
  if (HYPRE_INCLUDE_DIR AND HYPRE_LIBRARY AND MPI_C_FOUND)
    list(APPEND sources dbsFieldHypre.cxx)
    list(APPEND private_headers dbsFieldHypre.h)
    list(APPEND dbs_field_links "${HYPRE_LIBRARY}" MPI::MPI_C)
    list(APPEND dbs_field_definitions DBSPLAN_HAVE_HYPRE)
    message(STATUS "DBS::Field: hypre BoomerAMG back end (${HYPRE_LIBRARY})")
  elseif (DBSPLAN_WITH_HYPRE STREQUAL "ON")
    message(FATAL_ERROR "DBSPLAN_WITH_HYPRE is ON but hypre (HYPRE.h, libHYPRE) or MPI was not found (Debian: libhypre-dev)")
  else ()
    message(STATUS "DBS::Field: no hypre, the 'amg' linear solver is left out")
  endif ()
endif ()

if (NOT DBSPLAN_WITH_PETSC STREQUAL "OFF")
  find_package(PkgConfig QUIET)
  if (PkgConfig_FOUND)
    pkg_check_modules(DBS_PETSC QUIET IMPORTED_TARGET PETSc)
  endif ()
  if (DBS_PETSC_FOUND AND MPI_C_FOUND)
    list(APPEND sources dbsFieldPETScSolver.cxx)
    list(APPEND dbs_field_links PkgConfig::DBS_PETSC MPI::MPI_C)
    list(APPEND dbs_field_definitions DBSPLAN_HAVE_PETSC)
    message(STATUS "DBS::Field: PETSc ${DBS_PETSC_VERSION} back end")
  elseif (DBSPLAN_WITH_PETSC STREQUAL "ON")
    message(FATAL_ERROR "DBSPLAN_WITH_PETSC is ON but PETSc (pkg-config PETSc) or MPI was not found (Debian: libpetsc-real-dev)")
  else ()
    message(STATUS "DBS::Field: no PETSc, the 'petsc' linear solver is left out")
  endif ()
endif ()

vtk_module_add_module(DBS::Field
  CLASSES ${classes}
  SOURCES ${sources}
  PRIVATE_HEADERS ${private_headers})

vtk_module_link(DBS::Field PRIVATE Eigen3::Eigen ${dbs_field_links})
if (dbs_field_definitions)
  vtk_module_definitions(DBS::Field PRIVATE ${dbs_field_definitions})
endif ()
if (HYPRE_INCLUDE_DIR AND "DBSPLAN_HAVE_HYPRE" IN_LIST dbs_field_definitions)
  vtk_module_include(DBS::Field PRIVATE "${HYPRE_INCLUDE_DIR}")
endif ()
