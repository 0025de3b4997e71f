# The flowscene executable; it lands in <build>/bin/flowscene.
add_executable(flowscene main.cpp render_pipeline.cpp resampling_check.cpp render_accuracy.cpp trace_command.cpp accuracy_command.cpp histogram_command.cpp backends.cpp progress_bar.cpp)
target_link_libraries(flowscene PRIVATE flowscene::exporters flowscene::core CLI11::CLI11 flowscene_allocator flowscene_warnings)
target_compile_definitions(flowscene PRIVATE FLOWSCENE_BLENDER_ADDON_DIR="${PROJECT_SOURCE_DIR}/blender_addon")
