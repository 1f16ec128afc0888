#pragma once
// What a process holds of memory it has freed.

namespace toonkit {

// Hands the pages of memory freed so far back to the system. The executables' allocator
// (jemalloc, util/malloc_conf.cpp) otherwise keeps them, so that each frame reuses the pages
// the last one freed; called once a scene is loaded (and the renderer has reserved its
// buffers from what loading freed), it keeps the peak of a one-frame process where it was
// without that. Nothing without jemalloc (sanitizer builds, the tests).
void returnFreedMemory();

}  // namespace toonkit
