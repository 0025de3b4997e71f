#include "io/vdb_writer.h"

#include "util/errors.h"
#include "util/write_file.h"

#include <openvdb/io/File.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace flowscene {

namespace {

constexpr std::size_t uuid_offset = 8 + 4 + 4 + 4 + 1;  // magic, file version, library major/minor, flag
constexpr std::size_t uuid_length = 36;

// Two FNV-1a 64-bit hashes with different offsets: 128 bits for the UUID text.
class ContentHash {
 public:
  void add(const unsigned char* p, std::size_t n) {
    std::uint64_t a = a_, b = b_;
    for (std::size_t i = 0; i < n; ++i) {
      a = (a ^ p[i]) * 0x100000001b3ull;
      b = (b ^ p[i]) * 0x100000001b3ull;
    }
    a_ = a, b_ = b;
  }
  std::string uuid() const {
    char text[40];
    std::snprintf(text, sizeof text, "%08x-%04x-%04x-%04x-%012llx", unsigned(a_ >> 32), unsigned((a_ >> 16) & 0xffff),
                  unsigned(a_ & 0xffff), unsigned(b_ >> 48), static_cast<unsigned long long>(b_ & 0xffffffffffffull));
    return text;
  }

 private:
  std::uint64_t a_ = 0xcbf29ce484222325ull, b_ = 0x84222325cbf29ce4ull;
};

// OpenVDB writes a random UUID; this replaces it, in place, by a hash of the bytes
// after it. The file is hashed in 1 MiB pieces and only the 36 UUID bytes are
// rewritten (the whole file read into a string and written again took 1.1 s of a
// 183 MB trace volume's 2.2 s).
void replace_uuid(const std::filesystem::path& file) {
  std::fstream io(file, std::ios::binary | std::ios::in | std::ios::out);
  char head[uuid_offset + uuid_length];
  io.read(head, sizeof head);
  const bool looks_right = io && std::memcmp(head, " BDV", 4) == 0 && head[uuid_offset + 8] == '-' &&
                           head[uuid_offset + 13] == '-';
  if (!looks_right) throw RunError(file.string() + ": unexpected OpenVDB header layout; cannot make it deterministic");
  ContentHash hash;
  std::vector<unsigned char> piece(std::size_t(1) << 20);
  while (io) {
    io.read(reinterpret_cast<char*>(piece.data()), std::streamsize(piece.size()));
    hash.add(piece.data(), std::size_t(io.gcount()));
  }
  if (!io.eof()) throw RunError(file.string() + ": cannot read it back");
  io.clear();
  const std::string uuid = hash.uuid();
  io.seekp(std::streamoff(uuid_offset));
  io.write(uuid.data(), std::streamsize(uuid.size()));
  io.flush();
  if (!io) throw RunError(file.string() + ": cannot write");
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
