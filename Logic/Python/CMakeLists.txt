# Copies the pure-Python half of the dbsplan package next to the wrapped
# extension modules in the build tree, and installs both.
set(dbs_python_root "${CMAKE_BINARY_DIR}/${DBSPLAN_PYTHON_DESTINATION}/dbsplan")

file(GLOB dbs_python_sources CONFIGURE_DEPENDS
  RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}/dbsplan"
  "${CMAKE_CURRENT_SOURCE_DIR}/dbsplan/*.py")
foreach (source IN LISTS dbs_python_sources)
  configure_file("dbsplan/${source}" "${dbs_python_root}/${source}" COPYONLY)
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
  install(FILES "dbsplan/${source}" DESTINATION "${DBSPLAN_PYTHON_DESTINATION}/dbsplan" COMPONENT python)
endforeach ()
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/install/_build_info.py"
  DESTINATION "${DBSPLAN_PYTHON_DESTINATION}/dbsplan" COMPONENT python)
