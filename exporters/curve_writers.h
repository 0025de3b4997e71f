// Streamlines to files people open elsewhere: CSV for scripts and spreadsheets,
// VTK XML PolyData (.vtp) for ParaView and VisIt.
#pragma once

#include "trace/curve_set.h"

#include <filesystem>
#include <vector>

namespace flowscene {

// Columns curve,x,y,z,arclength,speed; one row per point. Written atomically.
void write_curves_csv(const std::filesystem::path& path, const CurveSet& curves);

// PolyData with one polyline per curve: point data arclength, speed, time; cell
// data termination and termination_start (codes of the Termination enum, listed in
// the file's field data) and, when given, estimated_error (world units).
// Binary appended raw data, little-endian. Written atomically.
void write_curves_vtp(const std::filesystem::path& path, const CurveSet& curves,
                      const std::vector<double>* estimated_error = nullptr);

}  // namespace flowscene
