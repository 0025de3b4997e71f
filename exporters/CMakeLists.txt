# flowscene::exporters — writers of the exported scene (manifest, curves, VDB, POV-Ray).

# The POV-Ray macros ship inside the binary so an exported scene is self-contained.
file(READ ${PROJECT_SOURCE_DIR}/povray_templates/flowscene.inc FLOWSCENE_POVRAY_INC)
configure_file(povray_template.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/exporters/povray_template.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/povray_templates/flowscene.inc)

add_library(flowscene_exporters STATIC
  export_scene.cpp
  povray_writer.cpp
  curve_writers.cpp
  svg_plot.cpp
)
add_library(flowscene::exporters ALIAS flowscene_exporters)
target_include_directories(flowscene_exporters
  PUBLIC ${PROJECT_SOURCE_DIR}
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(flowscene_exporters PUBLIC flowscene::core PRIVATE flowscene_warnings)
