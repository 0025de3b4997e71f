#include "field/field_spec.h"

#include "field/builtin_fields.h"
#include "io/field_io.h"
#include "util/errors.h"

#include <filesystem>

namespace flowscene {

FieldSpec parse_field_spec(const std::string& text) {
  FieldSpec spec;
  std::string head = text, query;
  if (auto q = text.find('?'); q != std::string::npos) {
    head = text.substr(0, q);
    query = text.substr(q + 1);
    if (query.empty()) throw UsageError("field spec '" + text + "': nothing after '?'");
  }
  const std::string prefix = "builtin:";
  if (head.rfind(prefix, 0) == 0) {
    spec.builtin = true;
    spec.name = head.substr(prefix.size());
  } else {
    spec.name = head;
  }
  if (spec.name.empty()) throw UsageError("field spec '" + text + "': no field name");

  std::size_t start = 0;
  while (!query.empty() && start <= query.size()) {
    std::size_t amp = query.find('&', start);
    std::string item = query.substr(start, amp == std::string::npos ? std::string::npos : amp - start);
    std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
      throw UsageError("field spec '" + text + "': option '" + item + "' is not key=value");
    std::string key = item.substr(0, eq);
    if (!spec.options.emplace(key, item.substr(eq + 1)).second)
      throw UsageError("field spec '" + text + "': option '" + key + "' given twice");
    if (amp == std::string::npos) break;
    start = amp + 1;
  }
  return spec;
}

std::unique_ptr<Field> load_field(const FieldSpec& spec) {
  if (spec.builtin) return std::make_unique<UniformGrid>(make_builtin_field(spec.name, spec.options));
  if (!std::filesystem::exists(spec.name)) throw InputError(spec.name, "", "no such file");
  return read_field_file(spec.name, spec.options);
}

}  // namespace flowscene
