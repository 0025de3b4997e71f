#include "io/vdb_writer.h"

#include "util/errors.h"
#include "util/write_file.h"

#include <openvdb/io/File.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

namespace flowscene {

namespace {

constexpr std::size_t uuid_offset = 8 + 4 + 4 + 4 + 1;  // magic, file version, library major/minor, flag
constexpr std::size_t uuid_length = 36;

// Two FNV-1a 64-bit hashes with different offsets: 128 bits for the UUID text.
std::string content_uuid(const std::string& bytes, std::size_t from) {
  std::uint64_t a = 0xcbf29ce484222325ull, b = 0x84222325cbf29ce4ull;
  for (std::size_t i = from; i < bytes.size(); ++i) {
    auto c = static_cast<unsigned char>(bytes[i]);
    a = (a ^ c) * 0x100000001b3ull;
    b = (b ^ c) * 0x100000001b3ull;
  }
  char text[40];
  std::snprintf(text, sizeof text, "%08x-%04x-%04x-%04x-%012llx", unsigned(a >> 32), unsigned((a >> 16) & 0xffff),
                unsigned(a & 0xffff), unsigned(b >> 48), static_cast<unsigned long long>(b & 0xffffffffffffull));
  return text;
}

void replace_uuid(const std::filesystem::path& file) {
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const bool looks_right = bytes.size() > uuid_offset + uuid_length && bytes.compare(0, 4, " BDV") == 0 &&
                           bytes[uuid_offset + 8] == '-' && bytes[uuid_offset + 13] == '-';
  if (!looks_right) throw RunError(file.string() + ": unexpected OpenVDB header layout; cannot make it deterministic");
  bytes.replace(uuid_offset, uuid_length, content_uuid(bytes, uuid_offset + uuid_length));
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  if (!out) throw RunError(file.string() + ": cannot write");
}

}  // namespace

void write_vdb(const std::filesystem::path& path, const openvdb::GridPtrVec& grids) {
  write_via_temp(path, [&](const std::filesystem::path& tmp) {
    try {
      openvdb::io::File file(tmp.string());
      file.write(grids);
      file.close();
    } catch (const openvdb::Exception& e) {
      throw RunError(path.string() + ": " + e.what());
    }
    replace_uuid(tmp);
  });
}

}  // namespace flowscene
