install(DIRECTORY Electrodes Presets Cases Conductivity Frames
  DESTINATION "${DBSPLAN_RESOURCE_DESTINATION}"
  COMPONENT resources)
install(FILES "${CMAKE_SOURCE_DIR}/LICENSE" DESTINATION "${CMAKE_INSTALL_DATADIR}/doc/dbsplan" COMPONENT resources)
