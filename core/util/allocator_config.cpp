// The process-wide allocator's settings, linked into each flowscene executable
// (not into the library, which leaves the choice to its host program).
//
// flowscene's executables use jemalloc, as Debian's Blender does. Traced curves,
// OpenVDB leaves and dense volumes are hundreds of MB written once; on the 2-core
// machine a first-touched 4 KiB page costs several microseconds, and glibc's
// malloc hands big blocks back to the kernel on free, so every new array faults
// again. jemalloc keeps freed pages for reuse and, with thp:always, asks for
// transparent huge pages (Linux madvise), 512 times fewer faults. Measured on
// the 15,000-line trace volume at 512^2: `flowscene reference` 2.8 -> 1.8-2.0 s
// (its load 1.22 -> 0.66-0.79 s), `flowscene export` of tornado_trace 1.5-1.7 ->
// 1.2-1.45 s.
// Outputs do not depend on the allocator.
//
// jemalloc reads this string at its first allocation (its documented
// `malloc_conf` symbol); the MALLOC_CONF environment variable still overrides it.
extern "C" {
[[gnu::visibility("default"), gnu::used]] const char* malloc_conf = "thp:always,metadata_thp:auto";
}
