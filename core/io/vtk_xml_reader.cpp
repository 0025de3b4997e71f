// VTK XML files: ImageData (.vti), RectilinearGrid (.vtr) and StructuredGrid (.vts:
// node positions in <Points>, a curvilinear grid), as specified in "VTK
// File Formats" (VTK User's Guide, Kitware, ch. 19, "XML File Formats") and VTK's
// vtkXMLDataParser conventions for binary data:
//
//   <VTKFile type="ImageData" version="1.0" byte_order="LittleEndian"
//            header_type="UInt64" compressor="vtkZLibDataCompressor">
//     <ImageData WholeExtent="x0 x1 y0 y1 z0 z1" Origin="..." Spacing="...">
//       <Piece Extent="...">
//         <PointData Vectors="velocity">
//           <DataArray type="Float32" Name="velocity" NumberOfComponents="3"
//                      format="ascii|binary|appended" offset="0"> ... </DataArray>
//   ...
//   <AppendedData encoding="raw|base64"> _bytes </AppendedData>
//
// Binary payloads (base64 inline, or appended) start with a header of header_type
// integers: uncompressed, the payload's byte count; compressed, the block count, the
// block size, the last block's size and each block's compressed size, then the zlib
// blocks. Node (i, j, k) of an ImageData extent sits at Origin + (i, j, k) * Spacing.
//
// The XML is read by a small tag scanner (no XML library): it needs only tags,
// attributes and the text inside DataArray, and must stop where raw appended bytes
// begin, which an XML parser would reject.
#include "io/base64.h"
#include "io/field_readers.h"

#include "util/errors.h"

#include <zlib.h>

#include <algorithm>
#include <limits>
#include <cctype>
#include <cmath>
#include <optional>
#include <set>

namespace flowscene::io {

namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

struct XmlTag {
  std::string name;
  std::vector<std::pair<std::string, std::string>> attributes;
  bool closing = false, self_closing = false;
  std::size_t begin = 0, end = 0;  // offsets of '<' and one past '>'

  const std::string* attribute(std::string_view key) const {
    for (const auto& [k, v] : attributes)
      if (k == key) return &v;
    return nullptr;
  }
};

// Tags and the text between them, from the start of the document onwards.
class XmlScanner {
 public:
  XmlScanner(const std::string& path, std::string_view doc) : path_(path), doc_(doc) {}

  // The next tag (comments, <?...?> and <!...> skipped); false at the end.
  bool next(XmlTag& tag) {
    for (;;) {
      const std::size_t lt = doc_.find('<', pos_);
      if (lt == std::string_view::npos) {
        pos_ = doc_.size();
        return false;
      }
      if (doc_.compare(lt, 4, "<!--") == 0) {
        pos_ = skip_past(lt, "-->", "comment");
      } else if (doc_.compare(lt, 2, "<?") == 0) {
        pos_ = skip_past(lt, "?>", "declaration");
      } else if (doc_.compare(lt, 2, "<!") == 0) {
        pos_ = skip_past(lt, ">", "declaration");
      } else {
        parse_tag(lt, tag);
        return true;
      }
    }
  }
  std::size_t pos() const { return pos_; }
  std::string line_at(std::size_t offset) const {
    return line_place(1 + std::size_t(std::count(doc_.begin(), doc_.begin() + std::ptrdiff_t(offset), '\n')));
  }

 private:
  std::size_t skip_past(std::size_t from, std::string_view end, const char* what) {
    const std::size_t at = doc_.find(end, from);
    if (at == std::string_view::npos) throw InputError(path_, line_at(from), std::string("unterminated XML ") + what);
    return at + end.size();
  }
  [[noreturn]] void malformed(std::size_t at, const std::string& problem) const {
    throw InputError(path_, line_at(at), "malformed XML tag: " + problem);
  }
  static bool name_char(char c) { return !is_space(c) && c != '/' && c != '>' && c != '=' && c != '<'; }

  void parse_tag(std::size_t lt, XmlTag& tag) {
    tag = XmlTag{};
    tag.begin = lt;
    std::size_t p = lt + 1;
    if (p < doc_.size() && doc_[p] == '/') tag.closing = true, ++p;
    const std::size_t name_start = p;
    while (p < doc_.size() && name_char(doc_[p])) ++p;
    if (p == name_start) malformed(lt, "no element name");
    tag.name = std::string(doc_.substr(name_start, p - name_start));
    for (;;) {
      while (p < doc_.size() && is_space(doc_[p])) ++p;
      if (p >= doc_.size()) malformed(lt, "<" + tag.name + " is never closed with '>'");
      if (doc_[p] == '>') {
        ++p;
        break;
      }
      if (doc_[p] == '/' && p + 1 < doc_.size() && doc_[p + 1] == '>') {
        tag.self_closing = true;
        p += 2;
        break;
      }
      const std::size_t key_start = p;
      while (p < doc_.size() && name_char(doc_[p])) ++p;
      if (p == key_start) malformed(p, "unexpected " + quote_token(doc_.substr(p, 1)) + " in <" + tag.name + ">");
      std::string key(doc_.substr(key_start, p - key_start));
      while (p < doc_.size() && is_space(doc_[p])) ++p;
      if (p >= doc_.size() || doc_[p] != '=') malformed(key_start, "attribute " + key + " has no value");
      ++p;
      while (p < doc_.size() && is_space(doc_[p])) ++p;
      if (p >= doc_.size() || (doc_[p] != '"' && doc_[p] != '\''))
        malformed(key_start, "attribute " + key + ": value must be quoted");
      const char quote = doc_[p++];
      const std::size_t close = doc_.find(quote, p);
      if (close == std::string_view::npos) malformed(key_start, "attribute " + key + ": unterminated value");
      tag.attributes.emplace_back(std::move(key), decode_entities(doc_.substr(p, close - p)));
      p = close + 1;
    }
    tag.end = p;
    pos_ = p;
  }

  static std::string decode_entities(std::string_view v) {
    std::string out;
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (v[i] != '&') {
        out += v[i];
        continue;
      }
      const std::size_t semi = v.find(';', i);
      const std::string_view e = semi == std::string_view::npos ? std::string_view{} : v.substr(i + 1, semi - i - 1);
      if (e == "amp") out += '&';
      else if (e == "lt") out += '<';
      else if (e == "gt") out += '>';
      else if (e == "quot") out += '"';
      else if (e == "apos") out += '\'';
      else {
        out += v[i];
        continue;
      }
      i = semi;
    }
    return out;
  }

  const std::string& path_;
  std::string_view doc_;
  std::size_t pos_ = 0;
};

enum class ArrayFormat { ascii, binary, appended };

// One <DataArray> and where its values are.
struct ArrayDesc {
  std::string parent;  // PointData, CellData, FieldData, Coordinates
  int piece = -1;
  std::string name, type_name;
  ScalarType type = ScalarType::f32;
  bool type_known = false;
  std::int64_t components = 1;
  ArrayFormat format = ArrayFormat::ascii;
  std::uint64_t offset = 0;                               // appended: from the byte after '_'
  std::vector<std::pair<std::size_t, std::size_t>> text;  // inline: text ranges directly inside
  std::size_t tag_begin = 0;
};

struct Piece {
  std::int64_t extent[6] = {0, 0, 0, 0, 0, 0};
  std::string active_vectors;  // PointData's Vectors attribute
  std::size_t tag_begin = 0;
  std::int64_t n(int axis) const { return extent[2 * axis + 1] - extent[2 * axis] + 1; }
  std::size_t count() const { return std::size_t(n(0)) * std::size_t(n(1)) * std::size_t(n(2)); }
};

std::optional<ScalarType> xml_scalar_type(std::string_view t) {
  if (t == "Int8") return ScalarType::i8;
  if (t == "UInt8") return ScalarType::u8;
  if (t == "Int16") return ScalarType::i16;
  if (t == "UInt16") return ScalarType::u16;
  if (t == "Int32") return ScalarType::i32;
  if (t == "UInt32") return ScalarType::u32;
  if (t == "Int64") return ScalarType::i64;
  if (t == "UInt64") return ScalarType::u64;
  if (t == "Float32") return ScalarType::f32;
  if (t == "Float64") return ScalarType::f64;
  return std::nullopt;
}

class VtkXmlReader {
 public:
  VtkXmlReader(const std::string& path, std::string_view doc, std::string wanted)
      : path_(path), doc_(doc), scanner_(path, doc), wanted_(std::move(wanted)) {}

  FieldFileContents read() {
    scan();
    return assemble();
  }

 private:
  [[noreturn]] void fail(const std::string& where, const std::string& problem) const {
    throw InputError(path_, where, problem);
  }
  std::string line_at(std::size_t offset) const { return scanner_.line_at(offset); }

  // Whitespace-separated numbers in an attribute; exactly count of them.
  std::vector<double> numbers(const XmlTag& tag, const char* key, std::size_t count, bool integers) {
    const std::string* v = tag.attribute(key);
    std::vector<double> out;
    if (!v) return out;
    std::size_t i = 0;
    while (i < v->size()) {
      while (i < v->size() && is_space((*v)[i])) ++i;
      const std::size_t start = i;
      while (i < v->size() && !is_space((*v)[i])) ++i;
      if (i == start) break;
      std::string_view t(v->data() + start, i - start);
      double d = 0;
      std::int64_t n = 0;
      const bool ok = integers ? token_to_int(t, n) : token_to_double(t, d);
      if (!ok)
        fail(line_at(tag.begin), "<" + tag.name + "> " + key + ": " + quote_token(t) +
                                     (integers ? " is not a whole number" : " is not a number"));
      out.push_back(integers ? double(n) : d);
    }
    if (out.size() != count)
      fail(line_at(tag.begin), "<" + tag.name + "> " + key + " needs " + std::to_string(count) + " numbers, found " +
                                   std::to_string(out.size()));
    return out;
  }

  void read_extent(const XmlTag& tag, const char* key, std::int64_t (&extent)[6]) {
    std::vector<double> e = numbers(tag, key, 6, true);
    if (e.empty()) fail(line_at(tag.begin), "<" + tag.name + "> has no " + key);
    for (int i = 0; i < 6; ++i) extent[i] = std::int64_t(e[std::size_t(i)]);
    for (int a = 0; a < 3; ++a)
      if (extent[2 * a + 1] < extent[2 * a])
        fail(line_at(tag.begin), "<" + tag.name + "> " + key + ": axis " + "xyz"[a] + " ends before it starts");
  }

  // ---- pass 1: the tags ---------------------------------------------------------
  void scan() {
    std::vector<std::string> stack;
    std::vector<std::size_t> open_arrays;  // index into arrays_ when the stack top is a DataArray
    XmlTag tag;
    std::size_t text_from = 0;
    bool seen_root = false;
    while (scanner_.next(tag)) {
      // Text directly inside a DataArray belongs to it.
      if (!stack.empty() && stack.back() == "DataArray" && tag.begin > text_from)
        arrays_[open_arrays.back()].text.emplace_back(text_from, tag.begin);
      text_from = tag.end;
      if (tag.closing) {
        if (stack.empty() || stack.back() != tag.name)
          fail(line_at(tag.begin), "</" + tag.name + "> does not close " +
                                       (stack.empty() ? std::string("any element") : "<" + stack.back() + ">"));
        if (tag.name == "DataArray") open_arrays.pop_back();
        stack.pop_back();
        continue;
      }
      const std::string parent = stack.empty() ? "" : stack.back();
      if (!seen_root) {
        if (tag.name != "VTKFile") fail(line_at(tag.begin), "not a VTK XML file (the root element is <" + tag.name + ">)");
        seen_root = true;
        read_root(tag);
      } else if (tag.name == dataset_ && parent == "VTKFile") {
        read_dataset(tag);
      } else if (tag.name == "Piece") {
        if (parent != dataset_ || stack.size() != 2)
          fail(line_at(tag.begin), "<Piece> outside <VTKFile><" + dataset_ + ">");
        Piece piece;
        piece.tag_begin = tag.begin;
        read_extent(tag, "Extent", piece.extent);
        for (int a = 0; a < 3; ++a)
          if (piece.extent[2 * a] < whole_[2 * a] || piece.extent[2 * a + 1] > whole_[2 * a + 1])
            fail(line_at(tag.begin), std::string("<Piece> Extent lies outside WholeExtent on axis ") + "xyz"[a]);
        pieces_.push_back(piece);
      } else if (tag.name == "PointData" && parent == "Piece") {
        if (const std::string* v = tag.attribute("Vectors")) pieces_.back().active_vectors = *v;
      } else if (tag.name == "DataArray") {
        // Only arrays of a piece's PointData, CellData or Coordinates are node data.
        const bool in_piece = stack.size() >= 2 && stack[stack.size() - 2] == "Piece";
        read_array_tag(tag, in_piece ? parent : "elsewhere");
        if (!tag.self_closing) open_arrays.push_back(arrays_.size() - 1);
      } else if (tag.name == "AppendedData") {
        start_appended(tag);
        return;  // raw bytes follow: nothing after them is XML we need
      }
      if (!tag.self_closing) stack.push_back(tag.name);
    }
    if (!seen_root) fail(line_place(1), "not a VTK XML file (no <VTKFile> element)");
  }

  void read_root(const XmlTag& tag) {
    const std::string* type = tag.attribute("type");
    if (!type) fail(line_at(tag.begin), "<VTKFile> has no type attribute");
    if (*type != "ImageData" && *type != "RectilinearGrid" && *type != "StructuredGrid")
      fail(line_at(tag.begin), "VTK XML type " + *type +
                                   " is not supported yet (readable: ImageData .vti, RectilinearGrid .vtr, "
                                   "StructuredGrid .vts)");
    dataset_ = *type;
    if (const std::string* v = tag.attribute("version")) version_ = *v;
    if (const std::string* v = tag.attribute("byte_order")) {
      if (*v == "BigEndian") big_endian_ = true;
      else if (*v != "LittleEndian") fail(line_at(tag.begin), "byte_order " + quote_token(*v) + " (LittleEndian or BigEndian)");
    }
    if (const std::string* v = tag.attribute("header_type")) {
      if (*v == "UInt64") header_size_ = 8;
      else if (*v != "UInt32") fail(line_at(tag.begin), "header_type " + quote_token(*v) + " (UInt32 or UInt64)");
    }
    if (const std::string* v = tag.attribute("compressor"); v && !v->empty()) {
      if (*v != "vtkZLibDataCompressor")
        fail(line_at(tag.begin), "compressor " + quote_token(*v) + " is not supported (only vtkZLibDataCompressor)");
      compressed_ = true;
    }
  }

  void read_dataset(const XmlTag& tag) {
    // Pieces are checked against the first element's extent as they come.
    if (have_whole_) fail(line_at(tag.begin), "a second <" + dataset_ + "> element");
    read_extent(tag, "WholeExtent", whole_);
    have_whole_ = true;
    std::int64_t n[3];
    for (int a = 0; a < 3; ++a) n[a] = whole_[2 * a + 1] - whole_[2 * a] + 1;
    geometry_.dims = checked_dims(path_, line_at(tag.begin), n[0], n[1], n[2], sizeof(float));
    if (dataset_ != "ImageData") return;
    std::vector<double> o = numbers(tag, "Origin", 3, false), s = numbers(tag, "Spacing", 3, false);
    std::vector<double> d = numbers(tag, "Direction", 9, false);
    if (!d.empty())
      for (int i = 0; i < 9; ++i)
        if (d[std::size_t(i)] != (i % 4 == 0 ? 1.0 : 0.0))
          fail(line_at(tag.begin), "<ImageData> Direction is not the identity; rotated images are not supported");
    if (!s.empty()) geometry_.spacing = {s[0], s[1], s[2]};
    // Node (i, j, k) of the extent sits at Origin + (i, j, k) * Spacing.
    const Point3 origin = o.empty() ? Point3{} : Point3{o[0], o[1], o[2]};
    geometry_.origin = {origin.x + double(whole_[0]) * geometry_.spacing.x,
                        origin.y + double(whole_[2]) * geometry_.spacing.y,
                        origin.z + double(whole_[4]) * geometry_.spacing.z};
    check_uniform_geometry(path_, line_at(tag.begin), geometry_);
  }

  void read_array_tag(const XmlTag& tag, const std::string& parent) {
    ArrayDesc a;
    a.parent = parent;
    a.piece = int(pieces_.size()) - 1;
    a.tag_begin = tag.begin;
    if (const std::string* v = tag.attribute("Name")) a.name = *v;
    const std::string* type = tag.attribute("type");
    if (!type) fail(line_at(tag.begin), "<DataArray " + a.name + "> has no type");
    a.type_name = *type;
    if (auto t = xml_scalar_type(*type)) a.type = *t, a.type_known = true;
    if (const std::string* v = tag.attribute("NumberOfComponents")) {
      if (!token_to_int(*v, a.components) || a.components < 1)
        fail(line_at(tag.begin), "<DataArray " + a.name + "> NumberOfComponents " + quote_token(*v));
    }
    const std::string* format = tag.attribute("format");
    const std::string f = format ? *format : "ascii";
    if (f == "ascii") a.format = ArrayFormat::ascii;
    else if (f == "binary") a.format = ArrayFormat::binary;
    else if (f == "appended") a.format = ArrayFormat::appended;
    else fail(line_at(tag.begin), "<DataArray " + a.name + "> format " + quote_token(f) + " (ascii, binary or appended)");
    if (a.format == ArrayFormat::appended) {
      const std::string* off = tag.attribute("offset");
      std::int64_t o = -1;
      if (!off || !token_to_int(*off, o) || o < 0)
        fail(line_at(tag.begin), "<DataArray " + a.name + "> is appended but has no valid offset");
      a.offset = std::uint64_t(o);
    }
    if (parent == "elsewhere") a.piece = -1;
    arrays_.push_back(std::move(a));
  }

  void start_appended(const XmlTag& tag) {
    const std::string* enc = tag.attribute("encoding");
    appended_base64_ = enc && *enc == "base64";
    if (enc && *enc != "raw" && *enc != "base64")
      fail(line_at(tag.begin), "<AppendedData> encoding " + quote_token(*enc) + " (raw or base64)");
    std::size_t p = tag.end;
    while (p < doc_.size() && is_space(doc_[p])) ++p;
    if (p >= doc_.size() || doc_[p] != '_')
      fail(line_at(tag.begin), "<AppendedData> must start its data with '_'");
    appended_ = p + 1;
    have_appended_ = true;
  }

  // ---- pass 2: payloads ---------------------------------------------------------
  static std::uint64_t load_uint(const char* p, int size, bool big_endian) {
    std::uint64_t v = 0;
    for (int i = 0; i < size; ++i) {
      const auto byte = static_cast<unsigned char>(p[big_endian ? i : size - 1 - i]);
      v = (v << 8) | byte;
    }
    return v;
  }

  // The decoded payload of a binary array (header + data, compressed or not) found in
  // data at `at`; `where(offset)` names a place for messages. Returns expected bytes.
  template <typename Where>
  std::string unpack(std::string_view data, std::size_t at, std::size_t expected, const ArrayDesc& a, Where where) {
    const int hs = header_size_;
    auto need = [&](std::size_t from, double bytes, const std::string& what) {
      if (double(from) + bytes > double(data.size()))
        fail(where(from), "DataArray " + a.name + ": " + what + " needs " + std::to_string(std::uint64_t(bytes)) +
                              " bytes, only " + std::to_string(data.size() > from ? data.size() - from : 0) +
                              " are left (truncated?)");
    };
    need(at, hs, "the header");
    if (!compressed_) {
      const std::uint64_t n = load_uint(data.data() + at, hs, big_endian_);
      if (n != expected)
        fail(where(at), "DataArray " + a.name + ": header says " + std::to_string(n) + " bytes, the extent needs " +
                            std::to_string(expected));
      need(at + std::size_t(hs), double(n), "the data");
      return std::string(data.substr(at + std::size_t(hs), expected));
    }
    const std::uint64_t blocks = load_uint(data.data() + at, hs, big_endian_);
    need(at, (double(blocks) + 3) * hs, "the compression header of " + std::to_string(blocks) + " blocks");
    const std::uint64_t block_size = load_uint(data.data() + at + std::size_t(hs), hs, big_endian_);
    std::uint64_t last = load_uint(data.data() + at + 2 * std::size_t(hs), hs, big_endian_);
    if (blocks > 0 && last == 0) last = block_size;  // VTK writes 0 when the last block is full
    const double total = blocks == 0 ? 0.0 : double(blocks - 1) * double(block_size) + double(last);
    if (total != double(expected) || last > block_size)
      fail(where(at), "DataArray " + a.name + ": compressed blocks hold " + std::to_string(std::uint64_t(total)) +
                          " bytes, the extent needs " + std::to_string(expected));
    // Every block's bytes present, and deflate expands at most 1032:1 (RFC 1951's
    // longest match per 2-bit code): checked before the output is made.
    double compressed = 0;
    for (std::uint64_t b = 0; b < blocks; ++b)
      compressed += double(load_uint(data.data() + at + std::size_t(3 + b) * std::size_t(hs), hs, big_endian_));
    need(at + std::size_t(3 + blocks) * std::size_t(hs), compressed, "the " + std::to_string(blocks) + " compressed blocks");
    if (double(expected) > 1032.0 * compressed + 64.0 * double(blocks))
      fail(where(at), "DataArray " + a.name + ": " + std::to_string(std::uint64_t(compressed)) +
                          " compressed bytes cannot inflate to the " + std::to_string(expected) + " the extent needs");
    std::string out(expected, '\0');
    std::size_t src = at + std::size_t(3 + blocks) * std::size_t(hs), dst = 0;
    for (std::uint64_t b = 0; b < blocks; ++b) {
      const std::uint64_t csize = load_uint(data.data() + at + std::size_t(3 + b) * std::size_t(hs), hs, big_endian_);
      need(src, double(csize), "compressed block " + std::to_string(b));
      const std::uint64_t want = b + 1 == blocks ? last : block_size;
      uLongf got = uLongf(want);
      const int rc = uncompress(reinterpret_cast<Bytef*>(out.data() + dst), &got,
                                reinterpret_cast<const Bytef*>(data.data() + src), uLong(csize));
      if (rc != Z_OK || got != want)
        fail(where(src), "DataArray " + a.name + ": zlib block " + std::to_string(b) + " does not decompress to " +
                             std::to_string(want) + " bytes (" + (rc == Z_OK ? "size differs" : zError(rc)) + ")");
      src += std::size_t(csize);
      dst += std::size_t(want);
    }
    return out;
  }

  // Appended base64 arrays run from their offset to the next array's offset.
  std::size_t appended_base64_end(std::uint64_t offset) const {
    std::size_t end = appended_;
    while (end < doc_.size() && (is_space(doc_[end]) || doc_[end] == '=' || std::isalnum(static_cast<unsigned char>(doc_[end])) ||
                                 doc_[end] == '+' || doc_[end] == '/'))
      ++end;
    for (const ArrayDesc& other : arrays_)
      if (other.format == ArrayFormat::appended && other.offset > offset && appended_ + other.offset < end)
        end = appended_ + std::size_t(other.offset);
    return end;
  }

  // The array's values in the file's byte order: count * components * size bytes.
  std::string payload(const ArrayDesc& a, std::size_t expected) {
    if (a.format == ArrayFormat::appended) {
      if (!have_appended_) fail(line_at(a.tag_begin), "DataArray " + a.name + " is appended but there is no <AppendedData>");
      if (double(appended_) + double(a.offset) > double(doc_.size()))
        fail(line_at(a.tag_begin), "DataArray " + a.name + ": offset " + std::to_string(a.offset) +
                                       " lies beyond the end of the file");
      const std::size_t start = appended_ + std::size_t(a.offset);
      if (!appended_base64_)
        return unpack(doc_, start, expected, a, [](std::size_t at) { return byte_place(at); });
      return unpack_base64(doc_.substr(start, appended_base64_end(a.offset) - start), start, expected, a);
    }
    std::string text;
    for (auto [from, to] : a.text) text.append(doc_.substr(from, to - from));
    return unpack_base64(text, a.text.empty() ? a.tag_begin : a.text.front().first, expected, a);
  }

  std::string unpack_base64(std::string_view text, std::size_t file_offset, std::size_t expected, const ArrayDesc& a) {
    std::string bytes;
    std::size_t bad = 0;
    if (!decode_base64(text, bytes, bad))
      fail(byte_place(file_offset + bad), "DataArray " + a.name + ": invalid base64 data");
    return unpack(bytes, 0, expected, a, [file_offset](std::size_t at) {
      return byte_place(file_offset) + " (decoded byte " + std::to_string(at) + ")";
    });
  }

  // values = count * components numbers as doubles (coordinates), any numeric type.
  std::vector<double> decode_doubles(const ArrayDesc& a, std::size_t values) {
    if (!a.type_known) fail(line_at(a.tag_begin), "DataArray " + a.name + ": type " + a.type_name + " is not numeric");
    std::vector<double> out;
    if (a.format == ArrayFormat::ascii) {
      ascii_values(a, values, [&](std::string_view t, std::size_t) {
        double v = 0;
        if (!token_to_double(t, v)) return false;
        out.push_back(v);
        return true;
      });
      return out;
    }
    const std::size_t size = scalar_size(a.type);
    const std::string bytes = payload(a, values * size);
    out.resize(values);
    for (std::size_t i = 0; i < values; ++i) out[i] = load_scalar(bytes.data() + i * size, a.type, big_endian_);
    return out;
  }

  // Each ASCII value takes at least two bytes of text (a digit and a separator):
  // a large array whose text is too short is refused before room is made for
  // what its extent claims. (A small one is read and counted, which names the
  // token or the count that is wrong.)
  void check_ascii_room(const ArrayDesc& a, std::size_t values) const {
    std::size_t text = 0;
    for (auto [from, to] : a.text) text += to - from;
    if (values > (std::size_t(1) << 20) && double(values) > 0.5 * double(text) + 1)
      fail(line_at(a.text.empty() ? a.tag_begin : a.text.back().second),
           "DataArray " + a.name + ": " + std::to_string(text) + " bytes of text cannot hold the " +
               std::to_string(values) + " values expected (truncated?)");
  }

  // Calls take(token, index) for each of exactly `values` ASCII tokens.
  template <typename Take>
  void ascii_values(const ArrayDesc& a, std::size_t values, Take take) {
    std::size_t n = 0;
    for (auto [from, to] : a.text) {
      std::size_t i = from;
      while (i < to) {
        while (i < to && is_space(doc_[i])) ++i;
        const std::size_t start = i;
        while (i < to && !is_space(doc_[i])) ++i;
        if (i == start) break;
        const std::string_view t = doc_.substr(start, i - start);
        if (n == values)
          fail(line_at(start), "DataArray " + a.name + ": more than the " + std::to_string(values) + " values expected");
        if (!take(t, n)) fail(line_at(start), "DataArray " + a.name + ": " + quote_token(t) + " is not a number");
        ++n;
      }
    }
    if (n != values)
      fail(line_at(a.text.empty() ? a.tag_begin : a.text.back().second),
           "DataArray " + a.name + ": " + std::to_string(n) + " values, expected " + std::to_string(values) +
               " (truncated?)");
  }

  // The chosen vectors of one piece, 3 * piece.count() values.
  VectorValues decode_vectors(const ArrayDesc& a, std::size_t nodes) {
    if (a.type != ScalarType::f32 && a.type != ScalarType::f64)
      fail(line_at(a.tag_begin), "DataArray " + a.name + " is " + a.type_name +
                                     "; only Float32 and Float64 vectors can be read");
    VectorValues v;
    v.is_double = a.type == ScalarType::f64;
    const std::size_t values = 3 * nodes;
    if (v.is_double) check_memory(path_, line_at(a.tag_begin), 3.0 * double(values) * 8, "the Float64 vectors");
    if (a.format == ArrayFormat::ascii) {
      check_ascii_room(a, values);
      if (v.is_double) v.d.resize(values);
      else v.f.resize(values);
      ascii_values(a, values, [&](std::string_view t, std::size_t i) {
        return v.is_double ? token_to_double(t, v.d[i]) : token_to_float(t, v.f[i]);
      });
      return v;
    }
    const std::string bytes = payload(a, values * scalar_size(a.type));
    load_vectors(bytes.data(), values, a.type, big_endian_, v);
    return v;
  }

  FieldFileContents assemble() {
    if (!have_whole_) fail(line_place(1), "no <" + dataset_ + "> element with a WholeExtent");
    if (pieces_.empty()) fail(line_place(1), "no <Piece> in <" + dataset_ + ">");

    // Which vectors: the option, else PointData's Vectors attribute, else the first
    // 3-component point array of the first piece.
    std::string name = wanted_;
    if (name.empty()) name = pieces_[0].active_vectors;
    std::vector<std::string> rows;
    std::string candidates;
    const ArrayDesc* first3 = nullptr;
    for (const ArrayDesc& a : arrays_) {
      if (a.piece != 0 || a.parent == "Coordinates" || a.parent == "Points") continue;
      const std::string where = a.parent == "PointData" ? "point" : a.parent == "CellData" ? "cell" : "field data";
      rows.push_back(a.name + ": " + where + " " + a.type_name +
                     (a.components > 1 ? ", " + std::to_string(a.components) + " components" : ""));
      if (a.parent == "PointData" && a.components == 3) {
        candidates += (candidates.empty() ? "" : ", ") + a.name;
        if (!first3) first3 = &a;
      }
    }
    if (name.empty() && first3) name = first3->name;
    if (name.empty()) fail(line_at(pieces_[0].tag_begin), "no 3-component array in <PointData>");

    // Pieces lie inside WholeExtent; together they must hold as many nodes as it
    // does to cover it, checked before arrays of its size are made.
    double piece_nodes = 0;
    for (const Piece& piece : pieces_) piece_nodes += double(piece.count());
    if (piece_nodes < double(geometry_.dims.count()))
      fail(line_place(1), "the pieces do not cover WholeExtent (" + std::to_string(std::uint64_t(piece_nodes)) +
                              " nodes in the pieces, " + std::to_string(geometry_.dims.count()) + " in the extent)");
    VectorValues whole;
    const bool single = pieces_.size() == 1 && pieces_[0].count() == geometry_.dims.count();
    std::vector<bool> covered;
    std::vector<double> coords[3];
    std::vector<bool> coord_set[3];
    std::vector<double> points;  // StructuredGrid node positions
    std::string points_place;
    std::string read_type;
    for (std::size_t p = 0; p < pieces_.size(); ++p) {
      const Piece& piece = pieces_[p];
      const ArrayDesc* vec = nullptr;
      std::vector<const ArrayDesc*> coord_arrays;
      for (const ArrayDesc& a : arrays_) {
        if (a.piece != int(p)) continue;
        if (a.parent == "PointData" && a.name == name && !vec) vec = &a;
        if (a.parent == "Coordinates" || a.parent == "Points") coord_arrays.push_back(&a);
      }
      if (!vec) {
        if (!wanted_.empty())
          throw UsageError(path_ + ": vectors=" + wanted_ + ": no point array of that name (3-component arrays: " +
                           (candidates.empty() ? "none" : candidates) + ")");
        fail(line_at(piece.tag_begin), "<Piece> has no point array " + quote_token(name));
      }
      if (vec->components != 3)
        fail(line_at(vec->tag_begin), "DataArray " + name + " has " + std::to_string(vec->components) +
                                          " components; vectors need 3");
      if (!read_type.empty() && read_type != vec->type_name)
        fail(line_at(vec->tag_begin), "pieces store " + name + " as both " + read_type + " and " + vec->type_name);
      read_type = vec->type_name;
      VectorValues values = decode_vectors(*vec, piece.count());

      if (dataset_ == "RectilinearGrid") {
        if (coord_arrays.size() != 3)
          fail(line_at(piece.tag_begin), "<Piece> needs 3 DataArrays in <Coordinates>, found " +
                                             std::to_string(coord_arrays.size()));
        for (int axis = 0; axis < 3; ++axis) {
          const ArrayDesc& c = *coord_arrays[std::size_t(axis)];
          const std::vector<double> local = decode_doubles(c, std::size_t(piece.n(axis)));
          check_coordinates(path_, line_at(c.tag_begin), char('x' + axis), local);
          const std::size_t n = std::size_t(whole_[2 * axis + 1] - whole_[2 * axis] + 1);
          if (coords[axis].empty()) coords[axis].assign(n, 0.0), coord_set[axis].assign(n, false);
          for (std::size_t i = 0; i < local.size(); ++i) {
            const std::size_t g = std::size_t(piece.extent[2 * axis] - whole_[2 * axis]) + i;
            if (coord_set[axis][g] && coords[axis][g] != local[i])
              fail(line_at(c.tag_begin), std::string("pieces disagree on ") + char('x' + axis) + " coordinate " +
                                             std::to_string(g));
            coords[axis][g] = local[i];
            coord_set[axis][g] = true;
          }
        }
      }

      if (dataset_ == "StructuredGrid") {
        if (coord_arrays.size() != 1 || coord_arrays[0]->components != 3)
          fail(line_at(piece.tag_begin), "<Piece> needs one 3-component DataArray in <Points>");
        const std::vector<double> local = decode_doubles(*coord_arrays[0], 3 * piece.count());
        if (points.empty()) points.assign(3 * geometry_.dims.count(), std::numeric_limits<double>::quiet_NaN());
        const std::int64_t ox = piece.extent[0] - whole_[0], oy = piece.extent[2] - whole_[2],
                           oz = piece.extent[4] - whole_[4];
        std::size_t src = 0;
        for (std::int64_t k = 0; k < piece.n(2); ++k)
          for (std::int64_t j = 0; j < piece.n(1); ++j, src += std::size_t(piece.n(0))) {
            const std::size_t node = std::size_t(ox) + std::size_t(geometry_.dims.nx) *
                                                           (std::size_t(oy + j) + std::size_t(geometry_.dims.ny) * std::size_t(oz + k));
            std::copy_n(local.begin() + std::ptrdiff_t(3 * src), 3 * std::size_t(piece.n(0)),
                        points.begin() + std::ptrdiff_t(3 * node));
          }
        points_place = line_at(coord_arrays[0]->tag_begin);
      }

      if (single) {
        whole = std::move(values);
        break;
      }
      if (p == 0) {
        whole.is_double = values.is_double;
        const std::size_t n = 3 * geometry_.dims.count();
        if (whole.is_double) whole.d.assign(n, 0.0);
        else whole.f.assign(n, 0.0f);
        covered.assign(geometry_.dims.count(), false);
      }
      // Copy the piece's rows of x into the whole grid.
      const std::int64_t ox = piece.extent[0] - whole_[0], oy = piece.extent[2] - whole_[2],
                         oz = piece.extent[4] - whole_[4];
      std::size_t src = 0;
      for (std::int64_t k = 0; k < piece.n(2); ++k)
        for (std::int64_t j = 0; j < piece.n(1); ++j) {
          const std::size_t node = std::size_t(ox) + std::size_t(geometry_.dims.nx) *
                                                         (std::size_t(oy + j) + std::size_t(geometry_.dims.ny) * std::size_t(oz + k));
          const std::size_t row = std::size_t(piece.n(0));
          if (whole.is_double) std::copy_n(values.d.begin() + std::ptrdiff_t(3 * src), 3 * row, whole.d.begin() + std::ptrdiff_t(3 * node));
          else std::copy_n(values.f.begin() + std::ptrdiff_t(3 * src), 3 * row, whole.f.begin() + std::ptrdiff_t(3 * node));
          std::fill_n(covered.begin() + std::ptrdiff_t(node), row, true);
          src += row;
        }
    }
    if (auto gap = std::find(covered.begin(), covered.end(), false); !single && gap != covered.end())
      fail(line_place(1), "the pieces do not cover WholeExtent (node " + std::to_string(gap - covered.begin()) +
                              " has no value)");
    if (dataset_ == "RectilinearGrid") {
      for (int axis = 0; axis < 3; ++axis) {
        if (std::find(coord_set[axis].begin(), coord_set[axis].end(), false) != coord_set[axis].end())
          fail(line_place(1), std::string("the pieces do not give every ") + char('x' + axis) + " coordinate");
        check_coordinates(path_, line_place(1), char('x' + axis), coords[axis]);
        geometry_.coords[axis] = std::move(coords[axis]);
      }
      geometry_.uniform = false;
    }

    for (std::string& row : rows)
      if (row.rfind(name + ": point ", 0) == 0) {
        row += " (read)";
        break;
      }
    const ArrayDesc* first = nullptr;
    for (const ArrayDesc& a : arrays_)
      if (!first && a.piece == 0 && a.parent == "PointData" && a.name == name) first = &a;
    std::string encoding = !first                                  ? ""
                           : first->format == ArrayFormat::ascii   ? "ascii"
                           : first->format == ArrayFormat::binary  ? "inline base64"
                           : appended_base64_                      ? "appended base64"
                                                                   : "appended raw";
    if (first && first->format != ArrayFormat::ascii) {
      if (compressed_) encoding += ", zlib";
      encoding += std::string(", header UInt") + (header_size_ == 8 ? "64" : "32");
    }
    FieldFileContents out;
    out.field = dataset_ == "StructuredGrid"
                    ? make_curvilinear_field(path_, points_place, geometry_.dims, std::move(points), std::move(whole))
                    : make_grid_field(geometry_, std::move(whole));
    out.format = "VTK XML " + dataset_ + (version_.empty() ? "" : " " + version_) + " (" + encoding + ", " +
                 (big_endian_ ? "BigEndian" : "LittleEndian") + ", " + std::to_string(pieces_.size()) +
                 (pieces_.size() == 1 ? " piece)" : " pieces)");
    out.arrays = std::move(rows);
    return out;
  }

  const std::string& path_;
  std::string_view doc_;
  XmlScanner scanner_;
  std::string wanted_;
  std::string dataset_, version_;
  bool big_endian_ = false, compressed_ = false;
  int header_size_ = 4;  // header_type UInt32 unless the file says UInt64
  std::int64_t whole_[6] = {0, 0, 0, 0, 0, 0};
  bool have_whole_ = false;
  GridGeometry geometry_;
  std::vector<Piece> pieces_;
  std::vector<ArrayDesc> arrays_;
  std::size_t appended_ = 0;
  bool have_appended_ = false, appended_base64_ = false;
};

}  // namespace

FieldFileContents read_vtk_xml(const std::string& path, const FieldOptions& options) {
  check_options(path, options, {"vectors"}, "VTK XML");
  const std::string bytes = read_file_bytes(path);
  auto it = options.find("vectors");
  VtkXmlReader reader(path, bytes, it == options.end() ? "" : it->second);
  return reader.read();
}

}  // namespace flowscene::io
