// A progress bar on stderr, drawn only when stderr is a terminal.
#pragma once

#include "util/progress.h"

namespace flowscene {

// A callback that draws "stage [#####     ] 50%" on stderr when it is a terminal,
// and does nothing otherwise (logs and CI stay clean).
ProgressCallback terminal_progress();

// Ends the current bar line, if one was drawn.
void finish_progress_line();

}  // namespace flowscene
