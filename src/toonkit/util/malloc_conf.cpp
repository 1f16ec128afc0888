// jemalloc's compiled-in options (read once, at the first allocation). thp:always asks the
// kernel for 2 MiB pages (madvise(MADV_HUGEPAGE)) on everything jemalloc maps, so the frame
// buffers, vertex arrays and glTF buffers fault in 512x fewer pages. MALLOC_CONF in the
// environment still overrides it, e.g. MALLOC_CONF=thp:default to compare.
extern "C" {
extern const char* malloc_conf;
const char* malloc_conf = "thp:always,metadata_thp:auto";
}
