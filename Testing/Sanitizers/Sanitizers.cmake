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
set(DBSPLAN_SANITIZER_ENV
  "ASAN_OPTIONS=detect_leaks=1:fast_unwind_on_malloc=0:allocator_may_return_null=1:max_allocation_size_mb=4096:abort_on_error=0:exitcode=86:strict_string_checks=1:detect_stack_use_after_return=0:check_initialization_order=1:suppressions=${dbs_sanitizer_dir}/asan.supp"
  "LSAN_OPTIONS=suppressions=${dbs_sanitizer_dir}/lsan.supp:print_suppressions=0"
  "UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:exitcode=87:suppressions=${dbs_sanitizer_dir}/ubsan.supp")
# CPython frees little at exit by design: leak checking is off in Python
# processes (README.md here says so); every other check stays on.
set(DBSPLAN_SANITIZER_PYTHON_ENV
  "LD_PRELOAD=${dbs_libasan}:${dbs_libubsan}"
  "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0:exitcode=86:detect_stack_use_after_return=0:suppressions=${dbs_sanitizer_dir}/asan.supp"
  "UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:exitcode=87:suppressions=${dbs_sanitizer_dir}/ubsan.supp")
message(STATUS "DBSPlan: AddressSanitizer + UndefinedBehaviorSanitizer (${dbs_libasan})")
