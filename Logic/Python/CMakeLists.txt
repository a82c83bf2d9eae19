# Copies the pure-Python half of the dbsplan package next to the wrapped
# extension modules in the build tree, and installs both.
set(dbs_python_root "${CMAKE_BINARY_DIR}/${DBSPLAN_PYTHON_DESTINATION}/dbsplan")

# Every .py under dbsplan/, subpackages (views/) included, keeps its folder.
file(GLOB_RECURSE dbs_python_sources CONFIGURE_DEPENDS
  RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}/dbsplan"
  "${CMAKE_CURRENT_SOURCE_DIR}/dbsplan/*.py")
foreach (source IN LISTS dbs_python_sources)
  configure_file("dbsplan/${source}" "${dbs_python_root}/${source}" COPYONLY)
endforeach ()
# A module removed or moved in the source tree must not stay importable from
# an old copy in the build tree.
file(GLOB_RECURSE dbs_python_copies RELATIVE "${dbs_python_root}" "${dbs_python_root}/*.py")
foreach (copy IN LISTS dbs_python_copies)
  if (NOT copy IN_LIST dbs_python_sources AND NOT copy STREQUAL "_build_info.py")
    file(REMOVE "${dbs_python_root}/${copy}")
  endif ()
endforeach ()

# Build facts the package needs at run time: which extension modules exist
# and where the resources are (source tree here, share/ once installed).
set(DBSPLAN_WRAPPED_MODULES "")
foreach (module IN LISTS dbs_wrapped_modules)
  get_property(library_name TARGET "${module}" PROPERTY "INTERFACE_vtk_module_library_name")
  list(APPEND DBSPLAN_WRAPPED_MODULES "\"${library_name}\"")
endforeach ()
list(JOIN DBSPLAN_WRAPPED_MODULES ", " DBSPLAN_WRAPPED_MODULES)

set(DBSPLAN_RESOURCE_DIR "${CMAKE_SOURCE_DIR}/Resources")
configure_file(_build_info.py.in "${dbs_python_root}/_build_info.py" @ONLY)
# Installed: relative to the package folder, so `cmake --install --prefix` works.
file(RELATIVE_PATH DBSPLAN_RESOURCE_DIR
  "/${DBSPLAN_PYTHON_DESTINATION}/dbsplan" "/${CMAKE_INSTALL_DATADIR}/dbsplan/Resources")
configure_file(_build_info.py.in "${CMAKE_CURRENT_BINARY_DIR}/install/_build_info.py" @ONLY)

foreach (source IN LISTS dbs_python_sources)
  get_filename_component(folder "${source}" DIRECTORY)
  install(FILES "dbsplan/${source}" DESTINATION "${DBSPLAN_PYTHON_DESTINATION}/dbsplan/${folder}"
    COMPONENT python)
endforeach ()
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/install/_build_info.py"
  DESTINATION "${DBSPLAN_PYTHON_DESTINATION}/dbsplan" COMPONENT python)
