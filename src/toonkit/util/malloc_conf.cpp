// jemalloc's compiled-in options (read once, at the first allocation). thp:always asks the
// kernel for 2 MiB pages (madvise(MADV_HUGEPAGE)) on everything jemalloc maps, so the frame
// buffers, vertex arrays and glTF buffers fault in 512x fewer pages. dirty_decay_ms:-1 keeps
// freed pages with the process instead of returning them over the next seconds: a process
// that renders several frames (validate, --time sequences, the benchmarks) frees a frame's
// image and buffers and asks for the same again a few milliseconds later, and each page
// returned meanwhile was faulted in and cleared again (13 huge pages a frame on the 1080p
// headline scene, 1.3 ms of its 27). What loading a scene freed is handed back once the
// renderer has reserved its largest buffers from it (Renderer::reserve(), returnFreedMemory()
// in util/memory.h), so a one-frame render's peak stays where it was.
// MALLOC_CONF in the environment still overrides it, e.g. MALLOC_CONF=thp:default to compare.
extern "C" {
extern const char* malloc_conf;
const char* malloc_conf = "thp:always,metadata_thp:auto,dirty_decay_ms:-1";
}
