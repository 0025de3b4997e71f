// Base64 decoding (RFC 4648, sec. 4) for VTK XML files' binary and appended data.
//
// VTK writes a compressed array as a padded base64 header followed by separately
// encoded data, so the decoder accepts concatenated encodings: a quantum ending in
// '=' closes one encoding and the next character may start another.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace flowscene::io {

// Appends the bytes text encodes to out, skipping ASCII whitespace. On a character
// outside the alphabet or misplaced padding returns false with bad_offset set to its
// offset in text.
bool decode_base64(std::string_view text, std::string& out, std::size_t& bad_offset);

}  // namespace flowscene::io
