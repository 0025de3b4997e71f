// Field specs: how users name a field on the command line and in scene files.
//
//   builtin:NAME[?key=value&key=value]   e.g. builtin:tornado?res=96&time=0
//   PATH[?key=value...]                  a file, read by read_field_file (io/field_io.h)
//
// parse_field_spec only splits the text; load_field builds the Field.
#pragma once

#include "field/field.h"

#include <map>
#include <memory>
#include <string>

namespace flowscene {

struct FieldSpec {
  bool builtin = false;
  std::string name;  // built-in name, or the file path
  std::map<std::string, std::string> options;
};

// Throws UsageError on malformed text (empty name, empty key, duplicate key, no '=').
FieldSpec parse_field_spec(const std::string& text);

// Builds the field a spec names. Throws UsageError for an unknown built-in or
// option, InputError for a missing or unreadable file.
std::unique_ptr<Field> load_field(const FieldSpec& spec);

}  // namespace flowscene
