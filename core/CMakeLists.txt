# flowscene::core — fields, tracing, shapes, volumes, scenes and the reference renderer.
find_package(ZLIB REQUIRED)  # VTK XML's vtkZLibDataCompressor blocks (io/vtk_xml_reader.cpp)
add_library(flowscene_core STATIC  # static: FindOpenVDB turns BUILD_SHARED_LIBS on for everyone
  util/write_file.cpp
  util/helper_thread.cpp
  field/uniform_grid.cpp
  field/rectilinear_grid.cpp
  field/curvilinear_grid.cpp
  field/builtin_fields.cpp
  field/field_spec.cpp
  field/derived_quantities.cpp
  io/field_io.cpp
  io/field_writers.cpp
  io/reader_support.cpp
  io/base64.cpp
  io/text_grid_reader.cpp
  io/vtk_legacy_reader.cpp
  io/vtk_xml_reader.cpp
  io/plot3d.cpp
  io/plot3d_field.cpp
  io/raw_sidecar_reader.cpp
  io/vdb_field_reader.cpp
  io/vdb_file.cpp
  io/vdb_writer.cpp
  trace/curve_set.cpp
  trace/seeding.cpp
  trace/dopri5.cpp
  trace/streamlines.cpp
  trace/evenly_spaced.cpp
  trace/accuracy.cpp
  shape/colormap.cpp
  shape/transfer_function.cpp
  shape/vector_color.cpp
  shape/simplify.cpp
  shape/mesh.cpp
  shape/contour_bands.cpp
  shape/section.cpp
  shape/thick_line.cpp
  shape/ribbon.cpp
  shape/appearance_texture.cpp
  volume/voxel_lattice.cpp
  volume/lic.cpp
  volume/speed_density.cpp
  volume/quantity_volume.cpp
  volume/resampling_error.cpp
  volume/streamline_density.cpp
  volume/trace_volume.cpp
  volume/isosurface_volume.cpp
  scene/manifest.cpp
  scene/scene_spec.cpp
  scene/build_scene.cpp
  scene/plan.cpp
  render/image.cpp
  render/compare.cpp
  render/raycaster.cpp
  render/trace_volume_render.cpp
  render/isosurface_render.cpp
  render/curvilinear_volume.cpp
  render/color_bar.cpp
)
add_library(flowscene::core ALIAS flowscene_core)
target_include_directories(flowscene_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flowscene_core
  PUBLIC OpenVDB::openvdb TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE flowscene_warnings embree PNG::PNG OpenEXR::OpenEXR Freetype::Freetype tomlplusplus::tomlplusplus ZLIB::ZLIB)
# The reference finds the texture footprints of a trace volume's every voxel at
# load (AppearanceSampler::footprints): GCC vectorizes that loop's clamps only when
# it may evaluate a float comparison whose operand could be NaN without trapping.
# flowscene reads no floating-point exception flags, and no result changes.
set_source_files_properties(render/trace_volume_render.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math")
