#include "io/vdb_file.h"

#include "io/reader_support.h"
#include "util/errors.h"

#include <openvdb/io/Archive.h>
#include <openvdb/io/Compression.h>
#include <openvdb/io/DelayedLoadMetadata.h>
#include <openvdb/io/GridDescriptor.h>
#include <openvdb/math/Maps.h>
#include <openvdb/openvdb.h>
#include <openvdb/points/StreamCompression.h>
#include <tbb/parallel_for.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <exception>
#include <filesystem>
#include <istream>
#include <limits>
#include <map>
#include <memory>
#include <new>
#include <optional>
#include <streambuf>

namespace flowscene {

namespace {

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

// One file's bytes for check_vdb_layout, through a ChunkedFileBuf: the tree walk
// reads a mask and a chunk header per leaf, a seek inside the buffer each. Every
// read is bounded by a limit (the file's end, or a grid's); a failure names the byte.
class FileBytes {
 public:
  explicit FileBytes(const std::string& path) : path_(path), buffer_(path), in_(&buffer_) {
    std::error_code ec;
    size_ = std::filesystem::file_size(path, ec);
    if (ec || !buffer_.is_open()) throw InputError(path, "", "cannot open");
  }

  std::uint64_t size() const { return size_; }
  std::istream& stream() { return in_; }

  [[noreturn]] void fail(std::uint64_t at, const std::string& problem) const {
    throw InputError(path_, io::byte_place(std::size_t(at)), problem);
  }
  // n bytes at `at`, which must end by limit (0: the file's end). A failure
  // says prefix + what (the message is built only then: the tree walk reads a
  // few fields per leaf).
  void bytes(std::uint64_t at, void* out, std::size_t n, std::string_view what, std::uint64_t limit = 0,
             std::string_view prefix = {}) {
    if (limit == 0 || limit > size_) limit = size_;
    if (at > limit || n > limit - at) {
      const std::string field = std::string(prefix).append(what);
      fail(at,
           limit == size_ ? "file ends inside " + field + " (truncated?)" : field + " runs past the end of its grid");
    }
    in_.clear();
    in_.seekg(std::streamoff(at));
    in_.read(static_cast<char*>(out), std::streamsize(n));
    if (!in_) fail(at, "cannot read " + std::string(prefix).append(what));
  }
  std::uint32_t u32(std::uint64_t at, std::string_view what, std::uint64_t limit = 0, std::string_view prefix = {}) {
    unsigned char b[4];
    bytes(at, b, 4, what, limit, prefix);
    return le32(b);
  }
  std::int64_t i64(std::uint64_t at, std::string_view what, std::uint64_t limit = 0, std::string_view prefix = {}) {
    unsigned char b[8];
    bytes(at, b, 8, what, limit, prefix);
    return std::int64_t(std::uint64_t(le32(b)) | std::uint64_t(le32(b + 4)) << 32);
  }
  static std::uint32_t le32(const unsigned char* b) {
    return std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 | std::uint32_t(b[3]) << 24;
  }

 private:
  const std::string& path_;
  ChunkedFileBuf buffer_;
  std::istream in_;
  std::uint64_t size_ = 0;
};

// Blosc 1's chunk header: version bytes, then the decompressed size, the block
// size and the compressed size (32-bit little-endian each).
constexpr std::size_t blosc_header_bytes = 16;

// How a FloatTree's or Vec3STree's values are stored (file versions 222-224).
struct TreeFormat {
  std::size_t value_bytes = 0;    // a value as tiles, backgrounds and inactive values store it
  std::size_t stored_bytes = 0;   // a value in a node's value block: half as many with half floats
  std::uint32_t compression = 0;  // the grid's COMPRESS_* flags
};

// The tree of one grid, walked as OpenVDB 10 reads it (tree/RootNode.h,
// InternalNode.h and LeafNode.h readTopology/readBuffers, io/Compression.h
// readCompressedValues), because OpenVDB trusts every count and chunk size it
// reads: a negative ("uncompressed") blosc or zip chunk size is read into the
// node's buffer before it is compared with the buffer's size, and a root tile
// count of 2^32-1 loops that often. Every count must fit in the grid's bytes,
// every chunk must hold exactly its node's values, nothing may run past the
// grid's end.
//
// The tree is the standard 5-4-3 one: a root of tiles and children, 32^3
// internal nodes of 16^3 internal nodes of 8^3 leaves. The topology comes first
// (per node its masks and value block, leaves just their value mask), then each
// leaf's buffer: its value mask again and its value block, in the order of the
// root's table (sorted by origin) and then of the child masks.
class TreeWalk {
 public:
  TreeWalk(FileBytes& file, const std::string& grid, const TreeFormat& format, std::uint64_t end)
      : file_(file), grid_(grid), format_(format), end_(end) {}

  // The tree starting at `at`; returns where its last leaf buffer ends.
  std::uint64_t run(std::uint64_t at) {
    at = skip(at, 4, "the tree's buffer count");  // OpenVDB only warns when it is not 1
    at = root_topology(at);
    for (const auto& entry : root_children_) {  // std::map order, as RootNode::readBuffers
      const Child& child = children_[entry.second];
      for (std::size_t leaf = child.first_leaf; leaf < child.end_leaf; ++leaf) at = leaf_buffer(at, masks_[leaf]);
    }
    return at;
  }

 private:
  using LeafMask = std::array<std::uint64_t, 8>;  // a leaf's 512 voxels
  struct Child {
    std::size_t first_leaf, end_leaf;  // its leaves in masks_
  };
  static constexpr std::uint64_t root_child_dim = 4096;  // voxels along a root child
  // The least a root child's topology takes: two 4 KB masks and a value block's flag byte.
  static constexpr std::uint64_t min_root_child = 12 + 2 * 4096 + 1;

  [[noreturn]] void fail(std::uint64_t at, const std::string& problem) const { file_.fail(at, grid_ + problem); }
  std::uint64_t left(std::uint64_t at) const { return at < end_ ? end_ - at : 0; }
  std::uint64_t skip(std::uint64_t at, std::uint64_t n, const char* what) const {
    if (n > left(at)) fail(at, std::string(what) + " (" + std::to_string(n) + " bytes) runs past the end of its grid");
    return at + n;
  }
  void read(std::uint64_t at, void* out, std::size_t n, const char* what) {
    file_.bytes(at, out, n, what, end_, grid_);
  }

  // Background, tile count and child count, the tiles (origin, value, active
  // byte), then each child (origin and topology).
  std::uint64_t root_topology(std::uint64_t at) {
    const std::uint64_t counts_at = skip(at, format_.value_bytes, "the background value");
    const std::uint32_t tiles = file_.u32(counts_at, "the root's tile count", end_, grid_);
    const std::uint32_t children = file_.u32(counts_at + 4, "the root's child count", end_, grid_);
    at = counts_at + 8;
    if (tiles == 0 && children == 0) return at;  // an empty tree
    const std::uint64_t tile_bytes = 12 + format_.value_bytes + 1;
    if (double(tiles) * double(tile_bytes) > double(left(at)))
      fail(counts_at, "the root's " + std::to_string(tiles) + " tiles of " + std::to_string(tile_bytes) +
                          " bytes cannot fit in the grid's remaining " + std::to_string(left(at)) +
                          " bytes (corrupt file)");
    at += tiles * tile_bytes;
    if (double(children) * double(min_root_child) > double(left(at)))
      fail(counts_at + 4, "the root's " + std::to_string(children) + " children of at least " +
                              std::to_string(min_root_child) + " bytes cannot fit in the grid's remaining " +
                              std::to_string(left(at)) + " bytes (corrupt file)");
    for (std::uint32_t c = 0; c < children; ++c) at = root_child(at);
    return at;
  }

  // A root child: its origin, then a 32^3 internal node. A later child at the
  // same origin replaces the earlier one in OpenVDB's table (whose buffers are
  // then never read), as here.
  std::uint64_t root_child(std::uint64_t at) {
    unsigned char b[12];
    read(at, b, 12, "a root child's origin");
    const std::array<std::int32_t, 3> origin = {std::int32_t(FileBytes::le32(b)), std::int32_t(FileBytes::le32(b + 4)),
                                                std::int32_t(FileBytes::le32(b + 8))};
    for (std::int32_t o : origin)
      if (std::uint32_t(o) % root_child_dim != 0)
        fail(at, "a root child's origin (" + std::to_string(origin[0]) + ", " + std::to_string(origin[1]) + ", " +
                     std::to_string(origin[2]) + ") is not a multiple of 4096 (corrupt file)");
    const std::size_t first = masks_.size();
    at = internal_topology(at + 12, 5);
    root_children_[origin] = children_.size();
    children_.push_back({first, masks_.size()});
    return at;
  }

  // An internal node of 2^(3 log2) values: child mask, value mask, the value
  // block (every value, tiles and child slots alike), then its children in
  // child-mask order: 16^3 internal nodes, or leaves (their value masks).
  std::uint64_t internal_topology(std::uint64_t at, int log2) {
    const std::size_t values = std::size_t(1) << (3 * log2), words = values / 64;
    std::array<std::uint64_t, 512> child_mask, value_mask;  // room for a 32^3 node's
    read(at, child_mask.data(), values / 8, "a node's child mask");
    read(at + values / 8, value_mask.data(), values / 8, "a node's value mask");
    const std::uint64_t values_at = at + values / 4;
    std::uint64_t next = value_block(values_at, values, ones(value_mask.data(), words));
    // Each child costs at least its masks (and a flag byte): a mask full of
    // children must fit before they are walked.
    const std::uint64_t min_child = log2 == 5 ? 2 * 512 + 1 : 64;
    const std::uint64_t children = ones(child_mask.data(), words);
    if (double(children) * double(min_child) > double(left(next)))
      fail(at, "a node's child mask holds " + std::to_string(children) + " children of at least " +
                   std::to_string(min_child) + " bytes, more than the grid's remaining " + std::to_string(left(next)) +
                   " bytes (corrupt file)");
    for (std::size_t w = 0; w < words; ++w)
      for (std::uint64_t bits = child_mask[w]; bits != 0; bits &= bits - 1) next = child_topology(next, log2);
    return next;
  }
  std::uint64_t child_topology(std::uint64_t at, int parent_log2) {
    if (parent_log2 == 5) return internal_topology(at, 4);
    LeafMask mask;
    read(at, mask.data(), sizeof mask, "a leaf's value mask");
    masks_.push_back(mask);
    return at + sizeof mask;
  }

  // A leaf's buffer: its value mask (OpenVDB's seekable streams skip it and keep
  // the topology's; other streams read it, so the two must agree), then its values.
  std::uint64_t leaf_buffer(std::uint64_t at, const LeafMask& topology) {
    LeafMask mask;
    read(at, mask.data(), sizeof mask, "a leaf's value mask");
    if (mask != topology) fail(at, "a leaf's value mask differs from the one in the tree's topology (corrupt file)");
    return value_block(at + sizeof mask, 512, ones(mask.data(), mask.size()));
  }

  // A node's values (io::readCompressedValues): a flag byte saying which
  // inactive values and selection mask follow, then the values themselves: only
  // the active ones when the grid is mask-compressed and the flag is not
  // NO_MASK_AND_ALL_VALS, else all `values`.
  std::uint64_t value_block(std::uint64_t at, std::size_t values, std::size_t active) {
    unsigned char flag = 0;
    read(at, &flag, 1, "a value block's flag byte");
    at += 1;
    switch (std::int8_t(flag)) {
      case openvdb::io::NO_MASK_AND_ONE_INACTIVE_VAL:
        at = skip(at, format_.value_bytes, "an inactive value");
        break;
      case openvdb::io::MASK_AND_NO_INACTIVE_VALS:
        at = skip(at, values / 8, "a selection mask");
        break;
      case openvdb::io::MASK_AND_ONE_INACTIVE_VAL:
        at = skip(at, format_.value_bytes + values / 8, "an inactive value and selection mask");
        break;
      case openvdb::io::MASK_AND_TWO_INACTIVE_VALS:
        at = skip(at, 2 * format_.value_bytes + values / 8, "two inactive values and a selection mask");
        break;
      default:  // no inactive values, or all of them (and any other flag: OpenVDB reads nothing more)
        break;
    }
    const bool only_active = (format_.compression & openvdb::io::COMPRESS_ACTIVE_MASK) &&
                             std::int8_t(flag) != openvdb::io::NO_MASK_AND_ALL_VALS;
    const std::size_t count = only_active ? active : values;
    // Half floats: an empty block stores nothing; full values store an empty chunk.
    if (count == 0 && format_.stored_bytes != format_.value_bytes) return at;
    return data(at, std::uint64_t(count) * format_.stored_bytes);
  }

  // io::readData: blosc wins over zip when both flags are set.
  std::uint64_t data(std::uint64_t at, std::uint64_t bytes) {
    if (format_.compression & openvdb::io::COMPRESS_BLOSC) return chunk(at, bytes, true);
    if (format_.compression & openvdb::io::COMPRESS_ZIP) return chunk(at, bytes, false);
    return skip(at, bytes, "an uncompressed value block");
  }

  // A chunk: a 64-bit size, then that many compressed bytes, or, when the size
  // is -n (or 0), n bytes stored as they are, which must be exactly the values'.
  std::uint64_t chunk(std::uint64_t at, std::uint64_t bytes, bool blosc) {
    const char* kind = blosc ? "blosc" : "zip";
    const std::int64_t size = file_.i64(at, blosc ? "a blosc chunk's size" : "a zip chunk's size", end_, grid_);
    if (size <= 0) {
      const std::uint64_t stored = 0 - std::uint64_t(size);
      if (stored != bytes)
        fail(at, std::string("a ") + kind + " chunk stored uncompressed holds " + std::to_string(stored) +
                     " bytes, its node's values take " + std::to_string(bytes) + " (corrupt file)");
      return skip(at + 8, stored, "a chunk stored uncompressed");
    }
    if (std::uint64_t(size) > left(at + 8))
      fail(at, std::string("a ") + kind + " chunk of " + std::to_string(size) +
                   " bytes runs past the end of its grid (" + std::to_string(left(at + 8)) + " bytes left)");
    if (blosc) blosc_header(at, std::uint64_t(size), bytes);
    return at + 8 + std::uint64_t(size);
  }

  // Blosc's 16-byte header: the decompressed size (bytes 4-7) must be the
  // values', and the compressed size (bytes 12-15), which blosc trusts as the
  // length of its input, must fit in the chunk.
  void blosc_header(std::uint64_t at, std::uint64_t size, std::uint64_t bytes) {
    if (size < blosc_header_bytes)
      fail(at, "a blosc chunk of " + std::to_string(size) + " bytes is shorter than blosc's header (corrupt file)");
    unsigned char header[blosc_header_bytes];
    read(at + 8, header, sizeof header, "a blosc header");
    const std::uint32_t decompressed = FileBytes::le32(header + 4), compressed = FileBytes::le32(header + 12);
    if (decompressed != bytes)
      fail(at + 12, "a blosc chunk decompresses to " + std::to_string(decompressed) +
                        " bytes, its node's values take " + std::to_string(bytes) + " (corrupt file)");
    if (compressed > size)
      fail(at + 20, "a blosc chunk's header claims " + std::to_string(compressed) +
                        " compressed bytes, the chunk has " + std::to_string(size) + " (corrupt file)");
  }

  static std::size_t ones(const std::uint64_t* words, std::size_t count) {
    std::size_t n = 0;
    for (std::size_t w = 0; w < count; ++w) n += std::size_t(std::popcount(words[w]));
    return n;
  }

  FileBytes& file_;
  const std::string& grid_;  // "grid N: ", the start of every message
  TreeFormat format_;
  std::uint64_t end_;
  std::vector<LeafMask> masks_;  // every leaf's topology mask, in topology order
  std::vector<Child> children_;  // the root's children in file order
  // origin -> children_ index, as OpenVDB keeps them (a later child replaces one at the same origin)
  std::map<std::array<std::int32_t, 3>, std::size_t> root_children_;
};

// check_vdb_layout: the file's layout (VDB file format: magic, version, UUID,
// metadata, then per grid a descriptor and the grid: its compression flags,
// metadata, transform and tree) against the file size. In a file with grid
// offsets each descriptor says where its grid ends and the next descriptor
// starts; in one without (a stream), each grid follows its descriptor and the
// next descriptor follows the grid, so checking stops at the first grid whose
// tree is not walked here.
class VdbLayoutCheck {
 public:
  explicit VdbLayoutCheck(const std::string& path) : path_(path), file_(path) {}

  // Throws the first problem in file order.
  void run() {
    std::optional<InputError> later;  // one found after grids whose trees wait in trees_
    try {
      headers();
    } catch (const InputError& e) {
      if (trees_.empty()) throw;
      later = e;
    }
    walk_trees();
    if (later) throw *later;
  }

 private:
  // The file's header, metadata and grid descriptors, and each grid's header; the
  // trees of a file with grid offsets wait in trees_.
  void headers() {
    char magic[8];
    file_.bytes(0, magic, 8, "the magic number");
    if (std::memcmp(magic, " BDV\0\0\0\0", 8) != 0) fail(0, "not an OpenVDB file (no ' BDV' magic number)");
    version_ = u32(8, "the file version");
    if (version_ > openvdb::OPENVDB_FILE_VERSION)
      fail(8, "file version " + std::to_string(version_) + " is newer than this OpenVDB reads (" +
                  std::to_string(openvdb::OPENVDB_FILE_VERSION) + ")");
    if (version_ < openvdb::OPENVDB_FILE_VERSION_BOOST_UUID) return;  // old layouts: OpenVDB alone
    // OpenVDB reads each grid's metadata and transform for tree_start, from a
    // stream tagged with the versions as its own reader tags it.
    const openvdb::VersionId library(u32(12, "the library version"), u32(16, "the library version"));
    openvdb::io::setVersion(file_.stream(), library, version_);
    char offsets = 0;
    file_.bytes(20, &offsets, 1, "the grid offsets flag");
    offsets_ = offsets != 0;
    char uuid[36];
    // Versions 220-221 hold a file-wide compression byte before the UUID.
    const std::uint64_t uuid_at = version_ >= openvdb::OPENVDB_FILE_VERSION_SELECTIVE_COMPRESSION &&
                                          version_ < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION
                                      ? 22
                                      : 21;
    file_.bytes(uuid_at, uuid, sizeof uuid, "the file's UUID");
    std::uint64_t at = uuid_at + sizeof uuid;
    at = check_metadata("", at, file_.size());
    const std::uint32_t grids = u32(at, "the grid count");
    at += 4;
    for (std::uint32_t g = 0; g < grids; ++g) {
      const std::optional<std::uint64_t> next = grid(g, at);
      if (!next) return;  // a stream's grid that is not walked: its end is unknown
      at = *next;
    }
  }

  // A grid's tree, found by headers() and walked by walk_trees().
  struct Tree {
    std::string label;
    TreeFormat format;
    std::uint64_t at, end;
  };
  // The trees in parallel, a stream of its own each, as the read that follows
  // reads the grids (a 183 MB trace volume's three trees: 45-50 ms on a loaded
  // 2-core VM, against 0.28-0.32 s to read them); the first problem in file
  // order is thrown.
  void walk_trees() const {
    std::vector<std::exception_ptr> errors(trees_.size());
    tbb::parallel_for(std::size_t(0), trees_.size(), [&](std::size_t i) {
      try {
        FileBytes file(path_);
        TreeWalk(file, trees_[i].label, trees_[i].format, trees_[i].end).run(trees_[i].at);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    });
    for (const std::exception_ptr& e : errors)
      if (e) std::rethrow_exception(e);
  }

  [[noreturn]] void fail(std::uint64_t at, const std::string& problem) const { file_.fail(at, problem); }
  std::uint32_t u32(std::uint64_t at, const std::string& what, std::uint64_t limit = 0) {
    return file_.u32(at, what, limit);
  }
  // OpenVDB strings (and metadata values): a 32-bit length, then the bytes, which
  // must end by `limit` (the file's end, or the grid's).
  std::uint64_t skip_string(std::uint64_t at, const std::string& what, std::uint64_t limit = 0) {
    if (limit == 0) limit = file_.size();
    const std::uint64_t n = u32(at, what);
    if (at + 4 + n > limit)
      fail(at, what + " of " + std::to_string(n) + " bytes runs past the end of " +
                   (limit == file_.size() ? "the file" : "its grid"));
    return at + 4 + n;
  }
  // A short string's text (a type name); longer ones are no name OpenVDB knows.
  std::string short_string(std::uint64_t at, const std::string& what) {
    const std::uint32_t n = u32(at, what);
    if (n > 256) return std::string(257, '?');
    std::string text(n, '\0');
    file_.bytes(at + 4, text.data(), n, what);
    return text;
  }

  // Grid g's descriptor at `at` (name, type, instance parent, three offsets) and
  // the grid; returns where the next descriptor starts, if known.
  std::optional<std::uint64_t> grid(std::uint32_t g, std::uint64_t at) {
    const std::string label = "grid " + std::to_string(g) + ": ";
    const std::uint64_t descriptor = at;
    at = skip_string(at, "a grid name");
    const std::uint64_t type_at = at;
    at = skip_string(at, "a grid type");
    const std::string type = registered_type(label, type_at);
    bool instance = false;  // a grid sharing another's tree: it has no blocks, its block offset stays 0
    if (version_ >= openvdb::OPENVDB_FILE_VERSION_GRID_INSTANCING) {
      const std::uint64_t name_at = at;
      at = skip_string(at, "a grid instance name");
      instance = at > name_at + 4;
    }
    std::int64_t pos[3];  // the grid, its blocks, its end
    file_.bytes(at, pos, sizeof pos, "the grid offsets");
    if (!offsets_) {  // a stream: the grid follows, up to where its tree ends
      const std::uint64_t start = at + sizeof pos;
      return grid_body(label, type, instance, start, file_.size());
    }
    const bool ordered = instance ? pos[0] <= pos[2] : pos[0] <= pos[1] && pos[1] <= pos[2];
    if (!(std::int64_t(at + sizeof pos) <= pos[0] && ordered))
      fail(at, label + "its offsets are out of order (corrupt file)");
    if (std::uint64_t(pos[2]) > file_.size())
      fail(descriptor, label + "ends at byte " + std::to_string(pos[2]) + ", the file has " +
                           std::to_string(file_.size()) + " (truncated?)");
    grid_body(label, type, instance, std::uint64_t(pos[0]), std::uint64_t(pos[2]));
    return std::uint64_t(pos[2]);  // the next descriptor follows this grid
  }

  // The descriptor's grid type, without the "_HalfFloat" suffix OpenVDB's
  // GridDescriptor adds for half floats; one OpenVDB does not know is refused
  // here, where its place is known (OpenVDB's message would quote its raw bytes).
  std::string registered_type(const std::string& label, std::uint64_t at) {
    std::string type = short_string(at, label + "a grid type");
    static const std::string half = "_HalfFloat";
    if (type.size() > half.size() && type.compare(type.size() - half.size(), half.size(), half) == 0)
      type.resize(type.size() - half.size());
    if (!openvdb::GridBase::isRegistered(type))
      fail(at, label + "unknown grid type " + io::quote_token(type) + " (corrupt file?)");
    return type;
  }

  // A grid's bytes [at, end): compression flags, metadata, transform, then (unless
  // it is an instance) its tree. Returns where the grid ends when that is known
  // (an instance, or a tree walked here).
  std::optional<std::uint64_t> grid_body(const std::string& label, const std::string& type, bool instance,
                                         std::uint64_t at, std::uint64_t end) {
    std::uint32_t compression = 0;
    std::uint64_t meta_at = at;
    if (version_ >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) {
      compression = u32(at, label + "the grid's compression flags", end);
      meta_at += 4;
    }
    check_grid_header(label, meta_at, end);
    const bool walked = type == openvdb::FloatGrid::gridType() || type == openvdb::Vec3SGrid::gridType();
    if (!instance && !(walked && version_ >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)) return std::nullopt;
    const TreeStart tree = tree_start(label, type, meta_at, end);
    if (instance) return tree.at;
    TreeFormat format;
    format.value_bytes = type == openvdb::FloatGrid::gridType() ? sizeof(float) : sizeof(openvdb::Vec3f);
    format.stored_bytes = tree.half ? format.value_bytes / 2 : format.value_bytes;
    format.compression = compression;
    if (!offsets_) return TreeWalk(file_, label, format, end).run(tree.at);  // the next grid follows it
    trees_.push_back({label, format, tree.at, end});
    return end;
  }

  struct TreeStart {
    std::uint64_t at;  // the tree's first byte
    bool half;         // its floats are stored as half floats
  };
  // OpenVDB reads the grid's metadata and transform here as Archive::readGrid
  // will (check_grid_header bounded every size in them), which gives where the
  // tree starts and whether it holds half floats (is_saved_as_half_float, as
  // the grid's metadata says). What OpenVDB refuses here its reader would refuse.
  TreeStart tree_start(const std::string& label, const std::string& type, std::uint64_t meta_at, std::uint64_t end) {
    std::istream& in = file_.stream();
    std::string problem;
    try {
      openvdb::GridBase::Ptr grid = openvdb::GridBase::createGrid(type);
      in.clear();
      in.seekg(std::streamoff(meta_at));
      grid->readMeta(in);
      grid->readTransform(in);
      const std::streamoff tree_at = in ? std::streamoff(in.tellg()) : -1;
      if (tree_at >= 0 && std::uint64_t(tree_at) <= end) return {std::uint64_t(tree_at), grid->saveFloatAsHalf()};
      problem = "they run past the end of the grid";
    } catch (const std::bad_alloc&) {
      problem = "out of memory";
    } catch (const std::exception& e) {
      problem = openvdb_text(e.what());
    }
    fail(meta_at, label + "OpenVDB cannot read its metadata and transform (" + problem + ")");
  }

  // A metadata map (the file's, or a grid's "grid N: "): a count, then per entry
  // a name, a type name and a value, which must end by `end`; returns where the
  // map ends. OpenVDB allocates each length it reads.
  std::uint64_t check_metadata(const std::string& grid, std::uint64_t at, std::uint64_t end) {
    const std::uint32_t entries = u32(at, grid + "the metadata count");
    at += 4;
    if (double(entries) * 12 > double(end - std::min(end, at)))
      fail(at - 4, grid + std::to_string(entries) + " metadata entries cannot fit in the " +
                       (grid.empty() ? "file" : "grid"));
    for (std::uint32_t e = 0; e < entries; ++e) {
      at = skip_string(at, grid + "a metadata name", end);
      const std::uint64_t type_at = at;
      at = skip_string(at, grid + "a metadata type", end);
      const std::uint64_t value_at = at;
      at = skip_string(at, grid + "a metadata value", end);
      check_metadata_value(grid, short_string(type_at, grid + "a metadata type"), value_at, end);
    }
    return at;
  }

  // A grid's metadata and its transform's type name.
  void check_grid_header(const std::string& grid, std::uint64_t at, std::uint64_t end) {
    at = check_metadata(grid, at, end);
    if (version_ >= openvdb::OPENVDB_FILE_VERSION_NEW_TRANSFORM) {
      const std::uint64_t map_at = at;
      at = skip_string(at, grid + "the transform type", end);
      if (short_string(map_at, grid + "the transform type") == openvdb::math::NonlinearFrustumMap::mapType())
        check_frustum(grid, at, end);
    }
  }

  // OpenVDB reads a typed value by its type's size, whatever size the file
  // gives: any other size would put OpenVDB's reading elsewhere than this
  // check's (onto lengths never checked). Strings and unknown types read the
  // size given; delayed-load metadata has a layout of its own.
  void check_metadata_value(const std::string& grid, const std::string& type, std::uint64_t value_at,
                            std::uint64_t end) {
    if (type == openvdb::io::DelayedLoadMetadata::staticTypeName()) return check_delayed_load(grid, value_at, end);
    if (type == openvdb::StringMetadata::staticTypeName() || !openvdb::Metadata::isRegisteredType(type)) return;
    const std::uint32_t size = u32(value_at, grid + "a metadata value");
    const openvdb::Index32 expected = openvdb::Metadata::createMetadata(type)->size();
    if (size != expected)
      fail(value_at, grid + "a metadata value of type " + io::quote_token(type) + " holds " + std::to_string(size) +
                         " bytes, not " + std::to_string(expected) + " (corrupt file)");
  }

  // A frustum map stores its second map's type name after a bounding box and
  // two doubles.
  void check_frustum(const std::string& grid, std::uint64_t at, std::uint64_t end) {
    const std::uint64_t box = version_ >= openvdb::OPENVDB_FILE_VERSION_FLOAT_FRUSTUM_BBOX ? 6 * 8 : 6 * 4;
    skip_string(at + box + 16, grid + "the frustum's second map type", end);
  }

  // OpenVDB's delayed-load metadata (io/DelayedLoadMetadata.cc readValue): a
  // leaf count, then a mask byte per leaf and (unless its size is 2^32-1) a
  // 64-bit size per leaf, each raw (size 0) or blosc-compressed (size > 0). Its
  // arrays are sized by the count and by the blosc headers, and its parts must
  // end within the value's bytes. Every leaf costs at least its 64-byte value
  // mask in the grid, which bounds a sane count.
  void check_delayed_load(const std::string& grid, std::uint64_t value_at, std::uint64_t end) {
    const std::string what = grid + "delayed-load metadata";
    const std::uint32_t size = u32(value_at, what);
    if (size == 0) return;
    const std::uint64_t value_end = value_at + 4 + size;
    const std::uint32_t leaves = u32(value_at + 4, what);
    if (double(leaves) * 64 > double(end - std::min(end, value_at)))
      fail(value_at + 4, what + " counts " + std::to_string(leaves) +
                             " leaves, more than the grid's bytes can hold (corrupt file)");
    std::uint64_t at = value_at + 8;
    at = delayed_load_part(what, at, value_end, leaves, false);
    delayed_load_part(what, at, value_end, std::uint64_t(leaves) * 8, true);
  }
  // One part: its 32-bit size, then its bytes; returns where it ends.
  std::uint64_t delayed_load_part(const std::string& what, std::uint64_t at, std::uint64_t value_end,
                                  std::uint64_t raw_bytes, bool may_be_absent) {
    const std::uint32_t size = u32(at, what, value_end);
    if (may_be_absent && size == std::numeric_limits<std::uint32_t>::max()) return at + 4;
    const std::uint64_t bytes = size == 0 ? raw_bytes : size;
    if (bytes > value_end - (at + 4))
      fail(at, what + ": a part of " + std::to_string(bytes) + " bytes runs past the value's end (corrupt file)");
    if (size == 0) return at + 4 + bytes;
    unsigned char header[blosc_header_bytes];
    if (size < sizeof header) fail(at, what + ": a blosc part shorter than blosc's header (corrupt file)");
    file_.bytes(at + 4, header, sizeof header, what);
    // OpenVDB pads a part of fewer bytes with zeros to BLOSC_PAD_BYTES before compressing it.
    const std::uint32_t decompressed = FileBytes::le32(header + 4);
    const bool padded = decompressed == std::uint32_t(openvdb::compression::BLOSC_PAD_BYTES) &&
                        raw_bytes <= std::uint64_t(openvdb::compression::BLOSC_PAD_BYTES);
    if ((decompressed != raw_bytes && !padded) || FileBytes::le32(header + 12) > size)
      fail(at + 4,
           what + ": a blosc part's header does not match its " + std::to_string(raw_bytes) + " bytes (corrupt file)");
    return at + 4 + bytes;
  }

  const std::string& path_;
  FileBytes file_;
  std::uint32_t version_ = 0;
  bool offsets_ = false;
  std::vector<Tree> trees_;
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
      throw InputError(path, "", openvdb_text(e.what()));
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
        errors[i] = openvdb_text(e.what());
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
      throw InputError(path_, "", openvdb_text(e.what()));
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

std::string openvdb_text(const std::string& text) {
  constexpr std::size_t most = 200;
  std::string out;
  for (std::size_t i = 0; i < text.size() && i < most; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    out += c >= 32 && c < 127 ? char(c) : '?';
  }
  return text.size() > most ? out + "..." : out;
}

void check_vdb_layout(const std::string& path) {
  openvdb::initialize();  // the layout check asks OpenVDB's registries about grid and metadata types
  VdbLayoutCheck(path).run();
}

std::vector<openvdb::GridBase::Ptr> read_grids_in_parallel(const std::string& path,
                                                           const std::vector<std::string>& names) {
  check_vdb_layout(path);
  return read_checked_grids_in_parallel(path, names);
}

std::vector<openvdb::GridBase::Ptr> read_checked_grids_in_parallel(const std::string& path,
                                                                   const std::vector<std::string>& names) {
  openvdb::initialize();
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
