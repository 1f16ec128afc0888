// Before any code built for TOONKIT_ARCH_LEVEL runs (this file is plain x86-64, and its
// constructor comes before every default-priority one): a CPU below the level gets a one-line
// error and exit status 1, not an illegal instruction somewhere later.
#include <unistd.h>

#include <cstdio>

#if defined(__x86_64__)
namespace {

__attribute__((constructor(101))) void checkArchitectureLevel() {
    __builtin_cpu_init();
    const char* level = TOONKIT_ARCH_LEVEL;
    bool ok = true;
    if (__builtin_strcmp(level, "x86-64-v4") == 0) ok = __builtin_cpu_supports("x86-64-v4");
    if (__builtin_strcmp(level, "x86-64-v3") == 0) ok = __builtin_cpu_supports("x86-64-v3");
    if (__builtin_strcmp(level, "x86-64-v2") == 0) ok = __builtin_cpu_supports("x86-64-v2");
    if (ok) return;
    std::fprintf(stderr,
                 "toonkit: this build is for %s CPUs and this one is not; rebuild here "
                 "(cmake -DTOONKIT_ARCH=auto) or for a lower level (-DTOONKIT_ARCH=x86-64-v3)\n",
                 level);
    _exit(1);
}

}  // namespace
#endif
