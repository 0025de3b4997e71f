// Progress reporting for long work. Library code calls the callback with a
// fraction in [0,1]; the CLI draws a bar on stderr only when it is a terminal.
#pragma once

#include <functional>
#include <string_view>

namespace flowscene {

using ProgressCallback = std::function<void(std::string_view stage, double fraction)>;

}  // namespace flowscene
