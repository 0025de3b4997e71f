// The per-format field readers behind read_field_file() and describe_field_file().
//
// Each reader takes the file's path (for messages and sidecars), checks the options
// it understands, and returns the Field together with what `flowscene info` shows
// about the file: a one-line format description and one line per array found.
// Readers throw InputError (file, place, problem) and UsageError (unknown option).
#pragma once

#include "field/field.h"
#include "io/reader_support.h"

#include <memory>
#include <string>
#include <vector>

namespace flowscene::io {

struct FieldFileContents {
  std::unique_ptr<Field> field;
  std::string format;               // e.g. "legacy VTK 3.0 BINARY, STRUCTURED_POINTS"
  std::vector<std::string> arrays;  // e.g. "vectors: point VECTORS, float (read)"
};

// Seed 001's text format (.txt, .dat). No options.
FieldFileContents read_text_grid(const std::string& path, const FieldOptions& options);

// Legacy VTK (.vtk). Options: vectors=NAME.
FieldFileContents read_vtk_legacy(const std::string& path, const FieldOptions& options);

// VTK XML ImageData (.vti) and RectilinearGrid (.vtr). Options: vectors=NAME.
FieldFileContents read_vtk_xml(const std::string& path, const FieldOptions& options);

// Raw binary with a JSON sidecar (.raw). No options.
FieldFileContents read_raw_sidecar(const std::string& path, const FieldOptions& options);

// PLOT3D grid + solution (io/plot3d.h) as a CurvilinearGrid. Options: q=FILE
// (required) and the variant overrides.
FieldFileContents read_plot3d_field(const std::string& path, const FieldOptions& options);

// OpenVDB (.vdb). Options: grid=NAME.
FieldFileContents read_vdb_field(const std::string& path, const FieldOptions& options);

}  // namespace flowscene::io
