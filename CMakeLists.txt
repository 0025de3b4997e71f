cmake_minimum_required(VERSION 3.25)
project(flowscene VERSION 0.1.0 LANGUAGES CXX)

# flowscene: 3D vector fields to publishable figures. See README.md and docs/.

option(FLOWSCENE_BUILD_TESTS "Build the unit, CLI and render tests" ON)
option(FLOWSCENE_BUILD_BENCH "Build the Google Benchmark programs" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Debian installs OpenVDB's find module beside its library, not on CMake's default path.
list(APPEND CMAKE_MODULE_PATH "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB")

find_package(OpenVDB REQUIRED)
# Images through libpng and OpenEXR, labels through FreeType (core/render/image.cpp
# says why not OpenImageIO).
find_package(PNG REQUIRED)
find_package(OpenEXR 3 CONFIG REQUIRED)
find_package(Freetype REQUIRED)
find_package(TBB REQUIRED)
find_package(embree 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tomlplusplus REQUIRED)
# jemalloc (as Debian's Blender links it): the executables' allocator, configured
# in core/util/allocator_config.cpp; Debian ships it with a pkg-config file only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(JEMALLOC REQUIRED IMPORTED_TARGET jemalloc)

# Warnings live in one INTERFACE target that every flowscene target links.
add_library(flowscene_warnings INTERFACE)
target_compile_options(flowscene_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wno-deprecated-declarations)

add_subdirectory(core)
# Linked into every flowscene executable: jemalloc and its settings.
add_library(flowscene_allocator OBJECT core/util/allocator_config.cpp)
target_link_libraries(flowscene_allocator PUBLIC PkgConfig::JEMALLOC)
add_subdirectory(exporters)
add_subdirectory(cli)

# The Blender add-on as an installable zip (Edit > Preferences > Add-ons > Install
# in Blender): <build>/flowscene_importer.zip, remade when an add-on file changes.
file(GLOB_RECURSE FLOWSCENE_ADDON_FILES CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/blender_addon
     ${PROJECT_SOURCE_DIR}/blender_addon/flowscene_importer/*.py
     ${PROJECT_SOURCE_DIR}/blender_addon/flowscene_importer/*.toml)
list(FILTER FLOWSCENE_ADDON_FILES EXCLUDE REGEX "__pycache__")
list(TRANSFORM FLOWSCENE_ADDON_FILES PREPEND ${PROJECT_SOURCE_DIR}/blender_addon/ OUTPUT_VARIABLE FLOWSCENE_ADDON_DEPENDS)
set(FLOWSCENE_ADDON_ZIP ${PROJECT_BINARY_DIR}/flowscene_importer.zip)
add_custom_command(OUTPUT ${FLOWSCENE_ADDON_ZIP}
  COMMAND ${CMAKE_COMMAND} -E tar cf ${FLOWSCENE_ADDON_ZIP} --format=zip --mtime=2000-01-01 ${FLOWSCENE_ADDON_FILES}
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/blender_addon
  DEPENDS ${FLOWSCENE_ADDON_DEPENDS}
  COMMENT "Zipping the Blender add-on")
add_custom_target(blender_addon_zip ALL DEPENDS ${FLOWSCENE_ADDON_ZIP})

if(FLOWSCENE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FLOWSCENE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
