#pragma once
// Copies past the cache, for the arrays a frame writes once and reads back later: they are
// larger than the cache, and an ordinary store that misses it first reads the line it is
// about to overwrite. With two threads on this project's machine that read was a third of
// the projection's time.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#if defined(__AVX__)
#include <immintrin.h>
#endif

namespace toonkit {

// n 4-byte words from `in` to `out` (bytes, as memcpy copies them), with 32-byte streamed
// stores from the first aligned word on where AVX is there. Call streamFence() before
// another thread may read `out`.
inline void streamCopy(const void* in, size_t n, void* out) {
    if (n == 0) return;  // an empty vector's data() may be null, which memcpy must not get
    const char* from = static_cast<const char*>(in);
    char* to = static_cast<char*>(out);
    size_t i = 0;
#if defined(__AVX__)
    for (; i < n && (reinterpret_cast<uintptr_t>(to + 4 * i) & 31) != 0; ++i)
        std::memcpy(to + 4 * i, from + 4 * i, 4);
    for (; i + 8 <= n; i += 8)
        _mm256_stream_si256(reinterpret_cast<__m256i*>(to + 4 * i),
                            _mm256_loadu_si256(reinterpret_cast<const __m256i*>(from + 4 * i)));
#endif
    std::memcpy(to + 4 * i, from + 4 * i, 4 * (n - i));
}

// streamCopy() of n floats (none NaN), each made at most `limit` on the way.
inline void streamCopyAtMost(const float* in, size_t n, float* out, float limit) {
    size_t i = 0;
#if defined(__AVX__)
    for (; i < n && (reinterpret_cast<uintptr_t>(out + i) & 31) != 0; ++i)
        out[i] = std::min(in[i], limit);
    const __m256 l = _mm256_set1_ps(limit);
    for (; i + 8 <= n; i += 8) _mm256_stream_ps(out + i, _mm256_min_ps(_mm256_loadu_ps(in + i), l));
#endif
    for (; i < n; ++i) out[i] = std::min(in[i], limit);
}

// Orders the streamed stores before the stores that follow (a thread pool's "done").
inline void streamFence() {
#if defined(__AVX__)
    _mm_sfence();
#endif
}

}  // namespace toonkit
