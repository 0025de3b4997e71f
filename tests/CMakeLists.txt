# Tests: gtest unit tests beside the concepts they test (label unit), command-line
# tests (label cli), the add-on's plain-Python tests (label addon) and render
# comparisons with the real Blender and POV-Ray (label render).
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(flowscene_unit_tests
  unit/test_uniform_grid.cpp
  unit/test_floor_int.cpp
  unit/test_write_file.cpp
  unit/test_helper_thread.cpp
  unit/test_builtin_fields.cpp
  unit/test_rk4.cpp
  unit/test_integrators.cpp
  unit/test_scene_and_manifest.cpp
  unit/test_render.cpp
  unit/test_image_io.cpp
  unit/test_vdb_file.cpp
  unit/test_raycaster.cpp
  unit/test_field_io.cpp
  unit/test_reader_fuzz_cases.cpp
  unit/test_derived_quantities.cpp
  unit/test_vector_color.cpp
  unit/test_streamline_density.cpp
  unit/test_simplify.cpp
  unit/test_lic.cpp
  unit/test_sections.cpp
  unit/test_curvilinear.cpp
  unit/test_plot3d.cpp
  unit/test_trace_volume.cpp
  unit/test_isosurface.cpp
  unit/test_ribbon.cpp
)
target_link_libraries(flowscene_unit_tests PRIVATE flowscene::core GTest::gtest_main flowscene_warnings)
# test_field_io: real files from ../shared/data (skipped when absent), zlib to write compressed VTI blocks.
find_package(ZLIB REQUIRED)
target_link_libraries(flowscene_unit_tests PRIVATE ZLIB::ZLIB)
target_compile_definitions(flowscene_unit_tests PRIVATE FLOWSCENE_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
gtest_discover_tests(flowscene_unit_tests PROPERTIES LABELS unit TIMEOUT 120 DISCOVERY_TIMEOUT 60)

# Stiff and extreme cases for tracing (label stability).
add_executable(flowscene_stability_tests unit/test_stability.cpp)
target_link_libraries(flowscene_stability_tests PRIVATE flowscene::core GTest::gtest_main flowscene_warnings)
gtest_discover_tests(flowscene_stability_tests PROPERTIES LABELS stability TIMEOUT 120 DISCOVERY_TIMEOUT 60)

# Any Python 3 runs the add-on's pure parsing tests and the report checks (stdlib only).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(FLOWSCENE_BIN $<TARGET_FILE:flowscene>)
set(TEST_WORK ${CMAKE_CURRENT_BINARY_DIR}/work)

add_test(NAME cli.bad_input
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_input.sh ${FLOWSCENE_BIN} ${TEST_WORK}/bad_input)
add_test(NAME cli.sample_and_trace
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/sample_and_trace.sh ${FLOWSCENE_BIN} ${TEST_WORK}/trace ${Python3_EXECUTABLE})
add_test(NAME cli.field_io
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/field_io_cli.sh ${FLOWSCENE_BIN} ${TEST_WORK}/field_io)
add_test(NAME cli.accuracy
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/accuracy.sh ${FLOWSCENE_BIN} ${TEST_WORK}/accuracy ${Python3_EXECUTABLE})
add_test(NAME cli.frames
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/frames.sh ${FLOWSCENE_BIN} ${TEST_WORK}/frames ${Python3_EXECUTABLE})
add_test(NAME cli.curvilinear
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/curvilinear.sh ${FLOWSCENE_BIN} ${TEST_WORK}/curvilinear ${Python3_EXECUTABLE}
          ${PROJECT_SOURCE_DIR}/../shared/data ${PROJECT_SOURCE_DIR}/examples)
set_tests_properties(cli.curvilinear PROPERTIES SKIP_REGULAR_EXPRESSION "skipped:")
add_test(NAME cli.accuracy_render
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/accuracy_render.sh ${FLOWSCENE_BIN} ${TEST_WORK}/accuracy_render ${Python3_EXECUTABLE})
add_test(NAME cli.print_inverted
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/print_inverted.sh ${FLOWSCENE_BIN} ${TEST_WORK}/print_inverted ${Python3_EXECUTABLE})
add_test(NAME cli.df3_bits
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/df3_bits.sh ${FLOWSCENE_BIN} ${TEST_WORK}/df3_bits ${Python3_EXECUTABLE})
add_test(NAME cli.histogram
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/histogram.sh ${FLOWSCENE_BIN} ${TEST_WORK}/histogram ${Python3_EXECUTABLE})
add_test(NAME cli.export_only_used
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/export_only_used.sh ${FLOWSCENE_BIN} ${TEST_WORK}/export_only_used
          ${PROJECT_SOURCE_DIR}/examples)
add_test(NAME cli.trace_volume
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/trace_volume.sh ${FLOWSCENE_BIN} ${TEST_WORK}/trace_volume
          ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples)
add_test(NAME cli.plan_matches_export
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/plan_matches_export.sh ${FLOWSCENE_BIN} ${TEST_WORK}/plan
          ${PROJECT_SOURCE_DIR}/examples)
add_test(NAME cli.allocator COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/allocator.sh ${FLOWSCENE_BIN})
set_tests_properties(cli.allocator cli.bad_input cli.sample_and_trace cli.field_io cli.accuracy cli.histogram cli.frames cli.export_only_used
                     cli.curvilinear cli.accuracy_render cli.print_inverted cli.df3_bits
                     cli.plan_matches_export cli.trace_volume PROPERTIES LABELS cli)

# The exported demo scene, shared by the add-on tests and the determinism check.
add_test(NAME fixture.export_demo
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/export_demo.sh ${FLOWSCENE_BIN} ${TEST_WORK}/exported)
set_tests_properties(fixture.export_demo PROPERTIES FIXTURES_SETUP exported_demo LABELS cli)

add_test(NAME cli.reference_deterministic
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/reference_deterministic.sh ${FLOWSCENE_BIN} ${TEST_WORK}/exported)
set_tests_properties(cli.reference_deterministic PROPERTIES FIXTURES_REQUIRED exported_demo LABELS cli)

add_test(NAME addon.manifest_io
  COMMAND ${Python3_EXECUTABLE} -m unittest -v test_manifest_io
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/addon)
set_tests_properties(addon.manifest_io PROPERTIES
  FIXTURES_REQUIRED exported_demo LABELS addon
  ENVIRONMENT "FLOWSCENE_EXPORTED_SCENE=${TEST_WORK}/exported;PYTHONPATH=${PROJECT_SOURCE_DIR}/blender_addon;PYTHONDONTWRITEBYTECODE=1")

# The add-on zip installed into the real Blender and used through its operator.
add_test(NAME addon.install_zip
  COMMAND blender -b --factory-startup --python-exit-code 1 --python ${CMAKE_CURRENT_SOURCE_DIR}/addon/install_zip.py
          -- ${FLOWSCENE_ADDON_ZIP} ${TEST_WORK}/exported/manifest.json)
set_tests_properties(addon.install_zip PROPERTIES FIXTURES_REQUIRED exported_demo LABELS addon TIMEOUT 300
                     PASS_REGULAR_EXPRESSION "installed from zip and imported"
                     ENVIRONMENT "BLENDER_USER_SCRIPTS=${TEST_WORK}/blender_user_scripts")
# The sidebar panel's controls change what they say, in the real Blender.
add_test(NAME addon.look_controls
  COMMAND blender -b --factory-startup --python-exit-code 1 --python ${CMAKE_CURRENT_SOURCE_DIR}/addon/look_controls.py
          -- ${PROJECT_SOURCE_DIR}/blender_addon ${TEST_WORK}/exported/manifest.json ${TEST_WORK}/look_controls)
set_tests_properties(addon.look_controls PROPERTIES FIXTURES_REQUIRED exported_demo LABELS addon TIMEOUT 300
                     PASS_REGULAR_EXPRESSION "look controls: tube radius")
# Meshes, 10,000 glyphs and an overlay imported from the add-on's sources into the
# real Blender, checked and rendered; the scene and render.png stay in the work folder.
add_test(NAME addon.import_meshes_glyphs
  COMMAND blender -b --factory-startup --python-exit-code 1
          --python ${CMAKE_CURRENT_SOURCE_DIR}/addon/import_meshes_glyphs.py
          -- ${PROJECT_SOURCE_DIR}/blender_addon ${TEST_WORK}/import_meshes_glyphs)
set_tests_properties(addon.import_meshes_glyphs PROPERTIES LABELS addon TIMEOUT 300
                     PASS_REGULAR_EXPRESSION "meshes, glyphs and overlays imported and rendered")

# The demo in validation mode through the reference, Blender and POV-Ray; images,
# diffs and report.json stay in tests/work/demo_validation for inspection.
add_test(NAME render.demo_validation
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/render/validation.sh ${FLOWSCENE_BIN} ${TEST_WORK}/demo_validation
          ${Python3_EXECUTABLE} 42)
set_tests_properties(render.demo_validation PROPERTIES LABELS render TIMEOUT 900)
# Known points: small tubes land within half a pixel of their projection in every
# renderer, for a perspective and an orthographic camera.
add_test(NAME render.known_points
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/render/known_points.sh ${FLOWSCENE_BIN} ${TEST_WORK}/known_points
          ${Python3_EXECUTABLE})
set_tests_properties(render.known_points PROPERTIES LABELS render TIMEOUT 900)
add_test(NAME render.transparent
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/render/transparent.sh ${FLOWSCENE_BIN} ${TEST_WORK}/transparent
          ${Python3_EXECUTABLE})
set_tests_properties(render.transparent PROPERTIES LABELS render TIMEOUT 900)
# Every example scene, the same way. Each example states its own threshold in a
# comment line "# validation_min_psnr = N" (30 dB when it does not), raised as the
# match improves.
file(GLOB FLOWSCENE_EXAMPLES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/*.toml)
foreach(example ${FLOWSCENE_EXAMPLES})
  get_filename_component(name ${example} NAME_WE)
  set(min_psnr 30)
  file(STRINGS ${example} threshold_line REGEX "^# validation_min_psnr = [0-9.]+$")
  if(threshold_line)
    string(REGEX REPLACE "^# validation_min_psnr = ([0-9.]+)$" "\\1" min_psnr "${threshold_line}")
  endif()
  # "# requires_data = PATH" (relative to the example): third-party data kept
  # beside the checkout; without it the test reports itself skipped.
  file(STRINGS ${example} data_line REGEX "^# requires_data = .+$")
  set(data_present TRUE)
  if(data_line)
    string(REGEX REPLACE "^# requires_data = (.+)$" "\\1" data_path "${data_line}")
    get_filename_component(example_dir ${example} DIRECTORY)
    if(NOT EXISTS ${example_dir}/${data_path})
      set(data_present FALSE)
    endif()
  endif()
  if(data_present)
    add_test(NAME render.example_${name}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/render/validation.sh ${FLOWSCENE_BIN} ${TEST_WORK}/example_${name}
              ${Python3_EXECUTABLE} ${min_psnr} ${example})
    # "# lit_min_psnr = N": the scene as written (lit, shadowed) must agree too.
    file(STRINGS ${example} lit_line REGEX "^# lit_min_psnr = [0-9.]+$")
    if(lit_line)
      string(REGEX REPLACE "^# lit_min_psnr = ([0-9.]+)$" "\\1" lit_psnr "${lit_line}")
      add_test(NAME render.example_${name}_lit
        COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/render/validation.sh ${FLOWSCENE_BIN} ${TEST_WORK}/example_${name}_lit
                ${Python3_EXECUTABLE} ${lit_psnr} ${example} lit)
      set_tests_properties(render.example_${name}_lit PROPERTIES LABELS render TIMEOUT 900)
    endif()
  else()
    add_test(NAME render.example_${name}
      COMMAND ${CMAKE_COMMAND} -E echo "skipped: ${data_path} is not beside the checkout")
    set_tests_properties(render.example_${name} PROPERTIES SKIP_REGULAR_EXPRESSION "skipped:")
  endif()
  set_tests_properties(render.example_${name} PROPERTIES LABELS render TIMEOUT 900)
endforeach()
