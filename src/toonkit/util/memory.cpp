#include "toonkit/util/memory.h"

#include <cstddef>

// jemalloc's control interface, when the executable links jemalloc; null otherwise.
extern "C" int mallctl(const char* name, void* oldp, size_t* oldlenp, void* newp, size_t newlen)
    __attribute__((weak));

namespace toonkit {

void returnFreedMemory() {
    // "arena.<MALLCTL_ARENAS_ALL>.purge": every arena, MALLCTL_ARENAS_ALL being 4096.
    if (mallctl) mallctl("arena.4096.purge", nullptr, nullptr, nullptr, 0);
}

}  // namespace toonkit
