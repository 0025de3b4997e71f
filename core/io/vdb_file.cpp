#include "io/vdb_file.h"

#include "io/reader_support.h"
#include "util/errors.h"

#include <openvdb/io/Archive.h>
#include <openvdb/io/GridDescriptor.h>
#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <memory>
#include <new>
#include <streambuf>

namespace flowscene {

namespace {

// check_vdb_layout: the file's layout (VDB file format: magic, version, UUID,
// metadata, then per grid a descriptor whose end offset is where the next one
// starts) against the file size.
class VdbLayoutCheck {
 public:
  explicit VdbLayoutCheck(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    std::error_code ec;
    size_ = std::filesystem::file_size(path, ec);
    if (ec || !in_) throw InputError(path, "", "cannot open");
  }

  void run() {
    char magic[8];
    bytes(0, magic, 8, "the magic number");
    if (std::memcmp(magic, " BDV\0\0\0\0", 8) != 0) fail(0, "not an OpenVDB file (no ' BDV' magic number)");
    const std::uint32_t version = u32(8, "the file version");
    if (version > openvdb::OPENVDB_FILE_VERSION)
      fail(8, "file version " + std::to_string(version) + " is newer than this OpenVDB reads (" +
                  std::to_string(openvdb::OPENVDB_FILE_VERSION) + ")");
    if (version < openvdb::OPENVDB_FILE_VERSION_BOOST_UUID) return;  // old layouts: OpenVDB alone
    char offsets = 0;
    bytes(20, &offsets, 1, "the grid offsets flag");
    if (!offsets) return;  // a stream without offsets: nothing to check ahead of OpenVDB
    char uuid[36];
    // Versions 220-221 hold a file-wide compression byte before the UUID.
    const std::uint64_t uuid_at = version >= openvdb::OPENVDB_FILE_VERSION_SELECTIVE_COMPRESSION &&
                                          version < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION
                                      ? 22
                                      : 21;
    bytes(uuid_at, uuid, sizeof uuid, "the file's UUID");
    std::uint64_t at = uuid_at + sizeof uuid;
    const std::uint32_t entries = u32(at, "the metadata count");
    at += 4;
    for (std::uint32_t e = 0; e < entries; ++e) {
      for (int part = 0; part < 3; ++part) at = skip_string(at, "a metadata entry");  // name, type, value
    }
    const std::uint32_t grids = u32(at, "the grid count");
    at += 4;
    for (std::uint32_t g = 0; g < grids; ++g) {
      const std::uint64_t descriptor = at;
      at = skip_string(at, "a grid name");
      at = skip_string(at, "a grid type");
      bool instance = false;  // a grid sharing another's tree: it has no blocks, its block offset stays 0
      if (version >= openvdb::OPENVDB_FILE_VERSION_GRID_INSTANCING) {
        const std::uint64_t name_at = at;
        at = skip_string(at, "a grid instance name");
        instance = at > name_at + 4;
      }
      std::int64_t pos[3];  // the grid, its blocks, its end
      bytes(at, reinterpret_cast<char*>(pos), sizeof pos, "the grid offsets");
      const bool ordered = instance ? pos[0] <= pos[2] : pos[0] <= pos[1] && pos[1] <= pos[2];
      if (!(std::int64_t(at + sizeof pos) <= pos[0] && ordered))
        fail(at, "grid " + std::to_string(g) + ": its offsets are out of order (corrupt file)");
      if (std::uint64_t(pos[2]) > size_)
        fail(descriptor, "grid " + std::to_string(g) + " ends at byte " + std::to_string(pos[2]) + ", the file has " +
                             std::to_string(size_) + " (truncated?)");
      check_grid_header(g, version, std::uint64_t(pos[0]), std::uint64_t(pos[2]));
      at = std::uint64_t(pos[2]);  // the next descriptor follows this grid
    }
  }

 private:
  [[noreturn]] void fail(std::uint64_t at, const std::string& problem) const {
    throw InputError(path_, io::byte_place(std::size_t(at)), problem);
  }
  void bytes(std::uint64_t at, char* out, std::size_t n, const std::string& what) {
    if (at + n > size_) fail(at, "file ends inside " + what + " (truncated?)");
    in_.seekg(std::streamoff(at));
    in_.read(out, std::streamsize(n));
    if (!in_) fail(at, "cannot read " + what);
  }
  std::uint32_t u32(std::uint64_t at, const std::string& what) {
    unsigned char b[4];
    bytes(at, reinterpret_cast<char*>(b), 4, what);
    return std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 | std::uint32_t(b[3]) << 24;
  }
  // OpenVDB strings (and metadata values): a 32-bit length, then the bytes, which
  // must end by `limit` (the file's end, or the grid's).
  std::uint64_t skip_string(std::uint64_t at, const std::string& what, std::uint64_t limit = 0) {
    if (limit == 0) limit = size_;
    const std::uint64_t n = u32(at, what);
    if (at + 4 + n > limit)
      fail(at, what + " of " + std::to_string(n) + " bytes runs past the end of " +
                   (limit == size_ ? "the file" : "its grid"));
    return at + 4 + n;
  }

  // A grid starts with its compression flags, its metadata (name, type name, value
  // per entry) and its transform's type name; OpenVDB allocates each length it reads.
  void check_grid_header(std::uint32_t g, std::uint32_t version, std::uint64_t at, std::uint64_t end) {
    const std::string grid = "grid " + std::to_string(g) + ": ";
    if (version >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) at += 4;  // the grid's compression flags
    const std::uint32_t entries = u32(at, grid + "the metadata count");
    at += 4;
    if (double(entries) * 12 > double(end - std::min(end, at)))
      fail(at - 4, grid + std::to_string(entries) + " metadata entries cannot fit in the grid");
    for (std::uint32_t e = 0; e < entries; ++e) {
      at = skip_string(at, grid + "a metadata name", end);
      const std::uint64_t type_at = at;
      at = skip_string(at, grid + "a metadata type", end);
      const std::uint64_t value_at = at;
      at = skip_string(at, grid + "a metadata value", end);
      if (value_at - type_at == 4 + 13 && read_text(type_at + 4, 13) == "__delayedload")
        check_delayed_load(grid, value_at, end - value_at);
    }
    if (version >= openvdb::OPENVDB_FILE_VERSION_NEW_TRANSFORM) skip_string(at, grid + "the transform type", end);
  }

  std::string read_text(std::uint64_t at, std::size_t n) {
    std::string text(n, '\0');
    bytes(at, text.data(), n, "a metadata type");
    return text;
  }

  // OpenVDB's delayed-load metadata sizes its arrays by a leaf count of its own
  // (one mask byte and one 64-bit size per leaf); every leaf costs at least its
  // 64-byte value mask in the grid, which bounds a sane count.
  void check_delayed_load(const std::string& grid, std::uint64_t value_at, std::uint64_t grid_bytes) {
    const std::uint32_t size = u32(value_at, grid + "delayed-load metadata");
    if (size == 0) return;
    const std::uint32_t leaves = u32(value_at + 4, grid + "delayed-load metadata");
    if (double(leaves) * 64 > double(grid_bytes))
      fail(value_at + 4, grid + "delayed-load metadata counts " + std::to_string(leaves) +
                             " leaves, more than the grid's bytes can hold (corrupt file)");
  }

  const std::string& path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
};

// A read-only file seen through one reused buffer. OpenVDB asks its stream for the
// position and seeks at every leaf; libstdc++'s filebuf answers each with an lseek
// system call and drops its buffer (196,000 lseeks and 99,000 reads for a 183 MB
// trace volume, a few microseconds each on a VM). Here a seek inside the buffer
// only moves the read pointer, and the buffer is refilled by pread.
class ChunkedFileBuf final : public std::streambuf {
 public:
  explicit ChunkedFileBuf(const std::string& path, std::size_t chunk = std::size_t(1) << 20)
      : fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC)), buffer_(chunk) {
    struct stat st {};
    if (fd_ >= 0 && ::fstat(fd_, &st) == 0) size_ = st.st_size;
    setg(buffer_.data(), buffer_.data(), buffer_.data());
  }
  ~ChunkedFileBuf() override {
    if (fd_ >= 0) ::close(fd_);
  }
  ChunkedFileBuf(const ChunkedFileBuf&) = delete;
  ChunkedFileBuf& operator=(const ChunkedFileBuf&) = delete;
  bool is_open() const { return fd_ >= 0; }

 protected:
  int_type underflow() override {
    if (gptr() < egptr()) return traits_type::to_int_type(*gptr());
    start_ += egptr() - eback();
    const std::size_t got = read_at(start_, buffer_.data(), buffer_.size());
    setg(buffer_.data(), buffer_.data(), buffer_.data() + got);
    return got == 0 ? traits_type::eof() : traits_type::to_int_type(buffer_[0]);
  }
  std::streamsize xsgetn(char* out, std::streamsize n) override {
    std::streamsize done = 0;
    while (done < n) {
      if (gptr() == egptr()) {
        // A read as large as the buffer bypasses it.
        if (std::size_t(n - done) >= buffer_.size()) {
          start_ += egptr() - eback();
          const std::size_t got = read_at(start_, out + done, std::size_t(n - done));
          start_ += off_t(got);
          setg(buffer_.data(), buffer_.data(), buffer_.data());
          return done + std::streamsize(got);
        }
        if (underflow() == traits_type::eof()) break;
      }
      const std::streamsize k = std::min<std::streamsize>(n - done, egptr() - gptr());
      std::memcpy(out + done, gptr(), std::size_t(k));
      gbump(int(k));
      done += k;
    }
    return done;
  }
  pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode which) override {
    if (!(which & std::ios_base::in)) return pos_type(off_type(-1));
    const off_t here = start_ + (gptr() - eback());
    const off_t target = dir == std::ios_base::beg ? off_t(off) : dir == std::ios_base::cur ? here + off : size_ + off;
    if (target < 0 || target > size_) return pos_type(off_type(-1));
    if (target >= start_ && target <= start_ + (egptr() - eback())) {
      setg(eback(), eback() + (target - start_), egptr());
    } else {  // the next read fills the buffer from there
      start_ = target;
      setg(buffer_.data(), buffer_.data(), buffer_.data());
    }
    return pos_type(off_type(target));
  }
  pos_type seekpos(pos_type pos, std::ios_base::openmode which) override {
    return seekoff(off_type(pos), std::ios_base::beg, which);
  }

 private:
  // Reads up to n bytes at `at`; fewer only at the end of the file (or on an error,
  // which the stream then sees as its end).
  std::size_t read_at(off_t at, char* out, std::size_t n) const {
    std::size_t got = 0;
    while (got < n) {
      const ssize_t r = ::pread(fd_, out + got, n - got, at + off_t(got));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) break;
      got += std::size_t(r);
    }
    return got;
  }

  int fd_ = -1;
  off_t size_ = 0;
  off_t start_ = 0;  // the file offset of buffer_[0]
  std::vector<char> buffer_;
};

// The file's header and grid descriptors, and each grid read from a stream of its
// own (OpenVDB's Archive gives its subclasses the reading of one grid from a
// descriptor; io::File would read through a filebuf).
class GridArchive final : public openvdb::io::Archive {
 public:
  explicit GridArchive(const std::string& path) : path_(path) {
    ChunkedFileBuf buffer(path, 64 << 10);
    if (!buffer.is_open()) throw InputError(path, "", "cannot open (" + std::string(std::strerror(errno)) + ")");
    std::istream in(&buffer);
    try {
      readHeader(in);
      openvdb::io::StreamMetadata::Ptr meta;
      tag(in, meta);
      openvdb::MetaMap().readMeta(in);
      has_offsets_ = inputHasGridOffsets();
      grids_at_ = in.tellg();
      if (!has_offsets_) return;  // a stream's layout: read() takes the grids in order
      for (std::int32_t i = 0, n = readGridCount(in); i < n && in; ++i) {
        openvdb::io::GridDescriptor gd;
        gd.read(in);
        descriptors_.push_back(gd);
        gd.seekToEnd(in);
      }
      if (!in) throw InputError(path, "", "the grid descriptors run past the end of the file (truncated?)");
    } catch (const openvdb::Exception& e) {
      throw InputError(path, "", e.what());
    }
  }
  openvdb::io::Archive::Ptr copy() const override { return std::make_shared<GridArchive>(*this); }

  bool has(const std::string& name) const { return !has_offsets_ || find(name) != nullptr; }

  // The named grids (null for an empty name), in parallel when the file has offsets.
  std::vector<openvdb::GridBase::Ptr> read(const std::vector<std::string>& names) const {
    std::vector<openvdb::GridBase::Ptr> grids(names.size());
    if (!has_offsets_) {
      read_in_order(names, grids);
      return grids;
    }
    std::vector<std::string> errors(names.size());
    tbb::parallel_for(std::size_t(0), names.size(), [&](std::size_t i) {
      if (names[i].empty()) return;
      try {
        const openvdb::io::GridDescriptor* gd = find(names[i]);
        if (!gd) throw openvdb::KeyError("no such grid in the file");
        grids[i] = read_one(*gd);
        if (gd->isInstance()) {  // a grid that shares another's tree
          const openvdb::io::GridDescriptor* parent = nullptr;
          for (const auto& other : descriptors_)
            if (other.uniqueName() == gd->instanceParentName()) parent = &other;
          if (!parent) throw openvdb::KeyError("its instance parent is missing");
          grids[i]->setTree(read_one(*parent)->baseTreePtr());
        }
      } catch (const std::bad_alloc&) {
        errors[i] = "OpenVDB ran out of memory reading it (corrupt sizes?)";
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
    });
    for (std::size_t i = 0; i < names.size(); ++i)
      if (!errors[i].empty()) throw InputError(path_, "grid '" + names[i] + "'", errors[i]);
    return grids;
  }

 private:
  // Tags a stream with the file's version and compression, as OpenVDB's readers
  // expect. The stream keeps the address of `meta` (the shared pointer itself),
  // which must outlive the reading.
  void tag(std::istream& in, openvdb::io::StreamMetadata::Ptr& meta) const {
    meta.reset(new openvdb::io::StreamMetadata);
    meta->setSeekable(true);
    openvdb::io::setStreamMetadataPtr(in, meta, /*transfer=*/false);
    auto* self = const_cast<GridArchive*>(this);  // these only read the archive's fields
    self->setFormatVersion(in);
    self->setLibraryVersion(in);
    self->setDataCompression(in);
  }

  // A grid's name, or its unique name ("name[N]" for the N-th of a name).
  static bool named(const openvdb::io::GridDescriptor& gd, const std::string& name) {
    return gd.gridName() == name || gd.uniqueName() == name ||
           openvdb::io::GridDescriptor::nameAsString(gd.uniqueName()) == name;
  }
  const openvdb::io::GridDescriptor* find(const std::string& name) const {
    for (const auto& gd : descriptors_)
      if (gd.gridName() == name) return &gd;
    for (const auto& gd : descriptors_)
      if (named(gd, name)) return &gd;
    return nullptr;
  }

  openvdb::GridBase::Ptr read_one(const openvdb::io::GridDescriptor& gd) const {
    ChunkedFileBuf buffer(path_);
    if (!buffer.is_open()) throw openvdb::IoError("cannot open the file again");
    std::istream in(&buffer);
    openvdb::io::StreamMetadata::Ptr meta;
    tag(in, meta);
    // (The constructor's GridDescriptor::read refused any unregistered grid type.)
    openvdb::GridBase::Ptr grid = openvdb::GridBase::createGrid(gd.gridType());
    grid->setSaveFloatAsHalf(gd.saveFloatAsHalf());
    gd.seekToGrid(in);
    Archive::readGrid(grid, gd, in);
    if (!in) throw openvdb::IoError("the file ends inside the grid (truncated?)");
    return grid;
  }

  // A file without grid offsets (written as a stream): every grid in order from
  // where the constructor stopped, the named ones kept, instances connected to
  // their parents' trees.
  void read_in_order(const std::vector<std::string>& names, std::vector<openvdb::GridBase::Ptr>& grids) const {
    ChunkedFileBuf buffer(path_);
    if (!buffer.is_open()) throw InputError(path_, "", "cannot open the file again");
    std::istream in(&buffer);
    try {
      openvdb::io::StreamMetadata::Ptr meta;
      tag(in, meta);
      in.seekg(grids_at_);
      std::vector<openvdb::io::GridDescriptor> read;
      NamedGridMap by_unique_name;
      for (std::int32_t i = 0, n = readGridCount(in); i < n && in; ++i) {
        openvdb::io::GridDescriptor gd;
        openvdb::GridBase::Ptr grid = gd.read(in);
        grid->setSaveFloatAsHalf(gd.saveFloatAsHalf());
        Archive::readGrid(grid, gd, in);
        read.push_back(gd);
        by_unique_name[gd.uniqueName()] = grid;
        for (std::size_t k = 0; k < names.size(); ++k)
          if (!grids[k] && !names[k].empty() && named(gd, names[k])) grids[k] = grid;
      }
      if (!in) throw InputError(path_, "", "the file ends inside a grid (truncated?)");
      for (const auto& gd : read) connectInstance(gd, by_unique_name);
    } catch (const openvdb::Exception& e) {
      throw InputError(path_, "", e.what());
    }
    for (std::size_t k = 0; k < names.size(); ++k)
      if (!names[k].empty() && !grids[k]) throw InputError(path_, "grid '" + names[k] + "'", "no such grid in the file");
  }

  std::string path_;
  bool has_offsets_ = false;
  std::streamoff grids_at_ = 0;  // where the grid count follows the file's metadata
  std::vector<openvdb::io::GridDescriptor> descriptors_;
};

}  // namespace

void check_vdb_layout(const std::string& path) { VdbLayoutCheck(path).run(); }

std::vector<openvdb::GridBase::Ptr> read_grids_in_parallel(const std::string& path,
                                                           const std::vector<std::string>& names) {
  openvdb::initialize();
  check_vdb_layout(path);
  // (OpenVDB's warnings go to std::cerr as they come: held back in a string, as
  // the field reader does, two reading threads would race on it.)
  try {
    const GridArchive archive(path);  // one look at the header first: a missing grid is named once
    for (const std::string& name : names)
      if (!name.empty() && !archive.has(name)) throw InputError(path, "grid '" + name + "'", "no such grid in the file");
    return archive.read(names);
  } catch (const std::bad_alloc&) {
    throw InputError(path, "", "OpenVDB ran out of memory reading the file (corrupt sizes?)");
  }
}

}  // namespace flowscene
