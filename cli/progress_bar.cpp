#include "progress_bar.h"

#include <unistd.h>

#include <cstdio>
#include <string>

namespace flowscene {

namespace {
bool g_line_open = false;
}

ProgressCallback terminal_progress() {
  if (!isatty(STDERR_FILENO)) return {};
  return [last = -1](std::string_view stage, double fraction) mutable {
    int percent = int(fraction * 100.0 + 0.5);
    if (percent == last) return;
    last = percent;
    const int width = 30, filled = percent * width / 100;
    std::fprintf(stderr, "\r%-10.*s [%s%s] %3d%%", int(stage.size()), stage.data(), std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), percent);
    std::fflush(stderr);
    g_line_open = true;
    if (percent >= 100) last = -1;
  };
}

void finish_progress_line() {
  if (g_line_open) std::fputc('\n', stderr);
  g_line_open = false;
}

}  // namespace flowscene
