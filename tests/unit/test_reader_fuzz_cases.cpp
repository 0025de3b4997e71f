// Inputs a mutation fuzzer of the field readers found mishandled (crashes, reads
// out of bounds, allocations sized by a header before the data is seen, errors
// of two lines), each reduced to a few lines. Every one must now end in one
// InputError naming the file, the place and the problem.
#include "io/field_io.h"
#include "util/errors.h"

#include "expect_error.h"
#include "temp_dir_test.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>

namespace flowscene {
namespace {

class ReaderFuzzCases : public testing::TempDirTest {
 protected:
  void bad(const std::string& name, const std::string& bytes, std::initializer_list<std::string> pieces) {
    SCOPED_TRACE(name);
    write(name, bytes);
    testing::expect_input_error([&] { read_field_file(file(name), {}); }, pieces);
  }
};

std::string repeated(const std::string& text, int times) {
  std::string out;
  for (int i = 0; i < times; ++i) out += text;
  return out;
}

const std::string vti_head = "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\">\n";
const std::string ascii_vectors = "<DataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\" format=\"ascii\">";

TEST_F(ReaderFuzzCases, SecondDatasetElementIsRefused) {
  // The pieces were checked against the first extent; a second element used to
  // replace it and the assembly wrote past the end of the grid.
  bad("twice.vti",
      vti_head + "<ImageData WholeExtent=\"0 1 0 0 0 0\" Origin=\"0 0 0\" Spacing=\"1 1 1\">\n" +
          "<Piece Extent=\"0 1 0 0 0 0\"><PointData>" + ascii_vectors + "1 0 0 1 0 0</DataArray></PointData></Piece>\n" +
          "</ImageData>\n<ImageData WholeExtent=\"0 9999 0 0 0 0\"></ImageData>\n</VTKFile>\n",
      {"twice.vti", "line 5", "a second <ImageData>"});
}

TEST_F(ReaderFuzzCases, HugeExtentsWithLittleDataAreRefusedBeforeAllocating) {
  const std::string big = "<ImageData WholeExtent=\"0 999 0 999 0 499\" Origin=\"0 0 0\" Spacing=\"1 1 1\">\n";
  bad("ascii.vti",
      vti_head + big + "<Piece Extent=\"0 999 0 999 0 499\"><PointData>\n" + ascii_vectors +
          "1 2 3</DataArray>\n</PointData></Piece></ImageData></VTKFile>\n",
      {"ascii.vti", "line 4", "5 bytes of text cannot hold the 1500000000 values"});
  bad("pieces.vti",
      vti_head + big + "<Piece Extent=\"0 1 0 0 0 0\"><PointData>\n" + ascii_vectors +
          "1 2 3 4 5 6</DataArray>\n</PointData></Piece></ImageData></VTKFile>\n",
      {"pieces.vti", "line 1", "do not cover WholeExtent", "2 nodes in the pieces, 500000000"});
  // zlib: one block said to inflate to 6 GB from 10 bytes (deflate expands 1032:1 at most).
  std::string header;
  for (std::uint64_t v : {1ull, 6000000000ull, 6000000000ull, 10ull})
    for (int b = 0; b < 8; ++b) header += char((v >> (8 * b)) & 0xff);
  const std::string zlib_head = "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                                "header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\">\n";
  const std::string zlib_file = zlib_head + big + "<Piece Extent=\"0 999 0 999 0 499\"><PointData>\n" +
                                "<DataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\" format=\"appended\" "
                                "offset=\"0\"/>\n</PointData></Piece></ImageData>\n<AppendedData encoding=\"raw\">_";
  bad("zlib.vti", zlib_file + header + std::string(10, 'x') + "\n</AppendedData></VTKFile>\n",
      {"zlib.vti", "byte " + std::to_string(zlib_file.size()), "10 compressed bytes cannot inflate to the 6000000000"});
  // Legacy ASCII coordinates: room for 900 million doubles was reserved before reading three.
  bad("coords.vtk",
      "# vtk DataFile Version 3.0\nt\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 900000000 1 1\n"
      "X_COORDINATES 900000000 float\n0 1 2\n",
      {"coords.vtk", "line 7", "file ends after 3 of 900000000 values"});
}

TEST_F(ReaderFuzzCases, SecondLegacyDimensionsIsRefused) {
  // The coordinates were counted against the first DIMENSIONS and the vectors
  // against the second: sampling then read past the coordinate arrays.
  bad("dims.vtk",
      "# vtk DataFile Version 3.0\nt\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 3 1 1\n"
      "X_COORDINATES 3 float\n0 1 2\nDIMENSIONS 9 9 9\nY_COORDINATES 1 float\n0\n",
      {"dims.vtk", "line 8", "a second DIMENSIONS"});
}

TEST_F(ReaderFuzzCases, CurvilinearGridFaultsAreTheFilesFaults) {
  // The grid's own check (every cell collapsed) was a usage error with no file.
  bad("collapsed.vtk",
      "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_GRID\nDIMENSIONS 2 2 2\nPOINTS 8 double\n" +
          repeated("1 1 1 ", 8) + "\nPOINT_DATA 8\nVECTORS v float\n" + repeated("1 0 0 ", 8) + "\n",
      {"collapsed.vtk", "line 6", "every cell is collapsed"});
}

TEST_F(ReaderFuzzCases, FileTextInMessagesIsQuoted) {
  // A newline inside an attribute made the message two lines.
  bad("compressor.vti",
      "<VTKFile type=\"ImageData\" version=\"1.0\" compressor=\"vtkZLib\nDataCompressor\">\n</VTKFile>\n",
      {"compressor.vti", "line 1", "compressor 'vtkZLib?DataCompressor' is not supported"});
  bad("type.vti", "<VTKFile type=\"Image\nData\" version=\"1.0\">\n</VTKFile>\n",
      {"type.vti", "line 1", "VTK XML type Image?Data is not supported"});
}

}  // namespace
}  // namespace flowscene
