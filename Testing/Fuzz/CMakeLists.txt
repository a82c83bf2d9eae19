# DBSPlan — BSD 3-Clause licence, see LICENSE.
# libFuzzer targets for the file readers (issue 18): a project of its own,
# built with clang (libFuzzer is clang's) into build-fuzz/ by `./dbsplan fuzz`.
# The readers' sources (Modules/IO, the resource guard of Modules/Core) are
# compiled into each target with -fsanitize=fuzzer,address,undefined; VTK is
# the system's, uninstrumented. README.md here says what runs and how long.
cmake_minimum_required(VERSION 3.16)
project(DBSPlanFuzz LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if (NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
endif ()
if (NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif ()
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonExecutionModel CommonMath CommonSystem IOCore IOImage IOXML
  vtksys zlib)

get_filename_component(dbs_root "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
# The export headers vtk_module_build would generate: nothing is exported
# from an executable.
file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/generated/vtkDBSIOModule.h"
  CONTENT "#pragma once\n#define VTKDBSIO_EXPORT\n#define VTKDBSIO_NO_EXPORT\n")
file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/generated/vtkDBSCoreModule.h"
  CONTENT "#pragma once\n#define VTKDBSCORE_EXPORT\n#define VTKDBSCORE_NO_EXPORT\n")

set(dbs_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer
  -fno-sanitize-recover=undefined -fsanitize=float-cast-overflow)
add_library(dbs_fuzz_readers STATIC
  "${dbs_root}/Modules/Core/dbsResourceGuard.cxx"
  "${dbs_root}/Modules/IO/dbsNiftiHeader.cxx"
  "${dbs_root}/Modules/IO/dbsNrrdFile.cxx"
  "${dbs_root}/Modules/IO/dbsReaderErrors.cxx"
  "${dbs_root}/Modules/IO/vtkDBSImageReader.cxx"
  "${dbs_root}/Modules/IO/vtkDBSMeditReader.cxx")
target_include_directories(dbs_fuzz_readers PUBLIC
  "${CMAKE_CURRENT_BINARY_DIR}/generated" "${dbs_root}/Modules/IO" "${dbs_root}/Modules/Core")
# The library gets coverage and sanitizers but not libFuzzer's main.
target_compile_options(dbs_fuzz_readers PRIVATE -fsanitize=fuzzer-no-link,address,undefined
  -fno-omit-frame-pointer -fno-sanitize-recover=undefined -fsanitize=float-cast-overflow)
target_link_libraries(dbs_fuzz_readers PUBLIC
  VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel VTK::CommonMath
  VTK::CommonSystem VTK::IOCore VTK::IOImage VTK::IOXML VTK::vtksys VTK::zlib)

# The image readers' targets are one source, built per file extension.
add_executable(fuzz_nifti fuzz_image.cxx)
target_compile_definitions(fuzz_nifti PRIVATE DBS_FUZZ_EXTENSION=".nii")
add_executable(fuzz_nrrd fuzz_image.cxx)
target_compile_definitions(fuzz_nrrd PRIVATE DBS_FUZZ_EXTENSION=".nrrd")
add_executable(fuzz_vti fuzz_image.cxx)
target_compile_definitions(fuzz_vti PRIVATE DBS_FUZZ_EXTENSION=".vti")
add_executable(fuzz_medit fuzz_medit.cxx)
foreach (target fuzz_nifti fuzz_nrrd fuzz_vti fuzz_medit)
  target_compile_options(${target} PRIVATE ${dbs_fuzz_flags})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${target} PRIVATE dbs_fuzz_readers)
endforeach ()

# The C++ tests of the readers, the writer and the diffusion filter, built
# with the same sanitizers (no libFuzzer) against the same sources: a quick
# sanitized run of those tests (`run_fuzz.sh` runs them first) that does not
# wait for the full sanitizer build of every module (build-sanitize/).
file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/generated/vtkDBSFiltersModule.h"
  CONTENT "#pragma once\n#define VTKDBSFILTERS_EXPORT\n#define VTKDBSFILTERS_NO_EXPORT\n")
set(dbs_sanitize_only -fsanitize=address,undefined -fno-omit-frame-pointer
  -fno-sanitize-recover=undefined -fsanitize=float-cast-overflow)
add_library(dbs_sanitized_units STATIC
  "${dbs_root}/Modules/Core/dbsResourceGuard.cxx"
  "${dbs_root}/Modules/IO/dbsAtomicFile.cxx"
  "${dbs_root}/Modules/IO/dbsNiftiHeader.cxx"
  "${dbs_root}/Modules/IO/dbsNrrdFile.cxx"
  "${dbs_root}/Modules/IO/dbsReaderErrors.cxx"
  "${dbs_root}/Modules/IO/vtkDBSImageReader.cxx"
  "${dbs_root}/Modules/IO/vtkDBSImageWriter.cxx"
  "${dbs_root}/Modules/IO/vtkDBSMeditReader.cxx"
  "${dbs_root}/Modules/Filters/vtkDBSAnisotropicDiffusion.cxx")
target_include_directories(dbs_sanitized_units PUBLIC
  "${CMAKE_CURRENT_BINARY_DIR}/generated" "${dbs_root}/Modules/IO" "${dbs_root}/Modules/Core"
  "${dbs_root}/Modules/Filters" "${dbs_root}/Testing/Cxx")
target_compile_options(dbs_sanitized_units PUBLIC ${dbs_sanitize_only})
target_link_options(dbs_sanitized_units PUBLIC -fsanitize=address,undefined)
target_link_libraries(dbs_sanitized_units PUBLIC
  VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel VTK::CommonMath
  VTK::CommonSystem VTK::IOCore VTK::IOImage VTK::IOXML VTK::vtksys VTK::zlib)
foreach (test TestMalformedInputs TestImageIO TestAnisotropicDiffusion)
  add_executable(sanitized_${test} "${dbs_root}/Testing/Cxx/${test}.cxx")
  target_link_libraries(sanitized_${test} PRIVATE dbs_sanitized_units)
endforeach ()
