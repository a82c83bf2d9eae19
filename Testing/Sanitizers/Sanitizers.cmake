# DBSPlan — BSD 3-Clause licence, see LICENSE.
# AddressSanitizer + UndefinedBehaviorSanitizer build (DBSPLAN_SANITIZE=ON,
# `./dbsplan test --sanitize`, its own folder build-sanitize/). Every target of
# this project (modules, Python wrappers, tests) is instrumented; VTK, CGAL,
# Mesa and CPython are the system's, uninstrumented. See README.md here.
if (NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  message(FATAL_ERROR "DBSPLAN_SANITIZE expects GCC (its libasan is preloaded into Python)")
endif ()
set(dbs_sanitize_flags
  -fsanitize=address,undefined
  # float-divide-by-zero and float-cast-overflow are not in "undefined" by
  # default; a NaN or huge value cast to an integer index is exactly the
  # kind of bug a malformed header causes.
  -fsanitize=float-cast-overflow
  -fno-omit-frame-pointer
  -fno-sanitize-recover=address)
add_compile_options(${dbs_sanitize_flags} -g -O1)
add_link_options(-fsanitize=address,undefined)

# What the tests need at run time (Testing/CMakeLists.txt adds it to every
# test's ENVIRONMENT): halt on the first UBSan report, the suppression files
# of this folder, and for Python (an uninstrumented interpreter loading
# instrumented extension modules) the runtime preloaded.
execute_process(COMMAND "${CMAKE_CXX_COMPILER}" -print-file-name=libasan.so
  OUTPUT_VARIABLE dbs_libasan OUTPUT_STRIP_TRAILING_WHITESPACE)
execute_process(COMMAND "${CMAKE_CXX_COMPILER}" -print-file-name=libubsan.so
  OUTPUT_VARIABLE dbs_libubsan OUTPUT_STRIP_TRAILING_WHITESPACE)
get_filename_component(dbs_libasan "${dbs_libasan}" REALPATH)
get_filename_component(dbs_libubsan "${dbs_libubsan}" REALPATH)
set(dbs_sanitizer_dir "${CMAKE_CURRENT_LIST_DIR}")
# ASan options common to every process: allocations above 4 GiB fail as
# std::bad_alloc (as under the 4 GiB RLIMIT_AS of the issue's probes, which
# ASan's shadow memory rules out), exit code 86 on a report.
set(dbs_asan_common "allocator_may_return_null=1:max_allocation_size_mb=4096:abort_on_error=0:exitcode=86:detect_stack_use_after_return=0:suppressions=${dbs_sanitizer_dir}/asan.supp")
set(dbs_ubsan "UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:exitcode=87:suppressions=${dbs_sanitizer_dir}/ubsan.supp")
set(dbs_lsan "LSAN_OPTIONS=suppressions=${dbs_sanitizer_dir}/lsan.supp:print_suppressions=0")
# C++ tests: leak checking on. Stacks of allocations are taken by the fast
# (frame-pointer) unwinder: the slow one (fast_unwind_on_malloc=0) unwinds
# through DWARF on every malloc and made the CGAL and solver tests several
# times slower. DBSPLAN_SANITIZE=1 lets a slow test choose a smaller input
# (Documentation/Reliability.md lists which).
set(DBSPLAN_SANITIZER_ENV
  "ASAN_OPTIONS=detect_leaks=1:strict_string_checks=1:check_initialization_order=1:${dbs_asan_common}"
  "${dbs_lsan}" "${dbs_ubsan}" "DBSPLAN_SANITIZE=1")
# The tests that read VTK XML files, where VTK 9.1 leaks (lsan.supp): VTK
# is built without frame pointers, so the suppression's VTK frame is only
# in the stack with the slow unwinder.
set(DBSPLAN_SANITIZER_SLOW_UNWIND_TESTS TestImageIO TestMalformedInputs)
set(DBSPLAN_SANITIZER_SLOW_UNWIND_ENV
  "ASAN_OPTIONS=detect_leaks=1:fast_unwind_on_malloc=0:strict_string_checks=1:check_initialization_order=1:${dbs_asan_common}"
  "${dbs_lsan}" "${dbs_ubsan}" "DBSPLAN_SANITIZE=1")
# The tests that start MPI (the AMG and PETSc back ends call MPI_Init):
# OpenMPI leaves its start-up allocations unfreed at MPI_Finalize (lsan.supp).
# Its libraries have no frame pointers and it unloads its plug-ins at exit
# (a leak's frames in them are then "<unknown module>", which no pattern
# matches), so these tests unwind slowly and keep the plug-ins loaded.
set(DBSPLAN_SANITIZER_MPI_TESTS TestFieldLinearSolvers)
set(DBSPLAN_SANITIZER_MPI_ENV ${DBSPLAN_SANITIZER_SLOW_UNWIND_ENV}
  "OMPI_MCA_mca_base_component_disable_dlclose=1")
# Python processes (an uninstrumented interpreter loading the instrumented
# extension modules): the runtimes preloaded. Leak checking: see
# DBSPLAN_SANITIZER_PYTHON_LEAKS below and README.md here.
set(DBSPLAN_SANITIZER_PYTHON_ENV
  "LD_PRELOAD=${dbs_libasan}:${dbs_libubsan}"
  "ASAN_OPTIONS=detect_leaks=0:${dbs_asan_common}"
  "${dbs_ubsan}")
message(STATUS "DBSPlan: AddressSanitizer + UndefinedBehaviorSanitizer (${dbs_libasan})")
