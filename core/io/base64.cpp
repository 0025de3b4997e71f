#include "io/base64.h"

#include <array>

namespace flowscene::io {

namespace {
constexpr std::array<signed char, 256> make_table() {
  std::array<signed char, 256> t{};
  for (auto& v : t) v = -1;
  const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  for (int i = 0; i < 64; ++i) t[static_cast<unsigned char>(alphabet[i])] = static_cast<signed char>(i);
  return t;
}
constexpr auto sextet = make_table();

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }
}  // namespace

bool decode_base64(std::string_view text, std::string& out, std::size_t& bad_offset) {
  out.reserve(out.size() + text.size() / 4 * 3 + 3);
  unsigned quantum = 0;  // up to 24 bits
  int have = 0;          // sextets in quantum
  int pads = 0;          // '=' seen in this quantum
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (is_space(c)) continue;
    if (c == '=') {
      // Padding may only fill positions 3 and 4 of a quantum.
      if (have + pads < 2) {
        bad_offset = i;
        return false;
      }
      ++pads;
      if (have + pads == 4) {
        if (have == 2) out += char((quantum >> 4) & 0xff);
        if (have == 3) {
          out += char((quantum >> 10) & 0xff);
          out += char((quantum >> 2) & 0xff);
        }
        quantum = 0, have = 0, pads = 0;
      }
      continue;
    }
    const int v = sextet[static_cast<unsigned char>(c)];
    if (v < 0 || pads > 0) {
      bad_offset = i;
      return false;
    }
    quantum = (quantum << 6) | unsigned(v);
    if (++have == 4) {
      out += char((quantum >> 16) & 0xff);
      out += char((quantum >> 8) & 0xff);
      out += char(quantum & 0xff);
      quantum = 0, have = 0;
    }
  }
  // Unpadded tails are common enough to accept; a lone sextet holds no byte.
  if (pads > 0 || have == 1) {
    bad_offset = text.size();
    return false;
  }
  if (have == 2) out += char((quantum >> 4) & 0xff);
  if (have == 3) {
    out += char((quantum >> 10) & 0xff);
    out += char((quantum >> 2) & 0xff);
  }
  return true;
}

}  // namespace flowscene::io
