// binTriangle() for eight triangles at once with AVX2, for the common case: all three
// vertices inside the clip planes, under 64 px (so the area fits 32 bits), not culled, and
// bounds of at most kEightSide × kEightSide pixel centres in one band. The same integer and
// float operations lane by lane, so the same fragments and depth bits (listed candidate by
// candidate when the lanes share a band: a band's order does not matter, rasterizer.h); any
// other lane goes through binTriangle(). Built where the build's -march has AVX2
// (TOONKIT_ARCH); without it binning.cpp's scalar path does everything.
#include "toonkit/raster/binning.h"

#if defined(__AVX2__)
#include <immintrin.h>

#include <array>
#include <bit>

namespace toonkit::binning {

namespace {

// The eight triangles' vertices, transposed to x, y, z and code across the lanes.
struct Lanes {
    __m256i X[3], Y[3];
    __m256 Z[3];
    __m256i code;     // or of the three outcodes
    __m256i codeAnd;  // and of the three
};

// Each vertex as one 16-byte load, transposed (cheaper than four gathers on the CPUs we
// measure on).
inline Lanes loadLanes(const BinContext& ctx, size_t t) {
    const uint32_t* idx = &ctx.draw.indices[t * 3];
    static_assert(sizeof(ScreenVertex) == 16);
    Lanes v;
    v.code = _mm256_setzero_si256();
    v.codeAnd = _mm256_set1_epi32(-1);
    for (int k = 0; k < 3; ++k) {
        auto load = [&](int l) {
            return _mm_loadu_si128(reinterpret_cast<const __m128i*>(&ctx.screen[idx[3 * l + k]]));
        };
        const __m256i a0 = _mm256_set_m128i(load(4), load(0)),
                      a1 = _mm256_set_m128i(load(5), load(1));
        const __m256i a2 = _mm256_set_m128i(load(6), load(2)),
                      a3 = _mm256_set_m128i(load(7), load(3));
        const __m256i t0 = _mm256_unpacklo_epi32(a0, a1), t1 = _mm256_unpacklo_epi32(a2, a3);
        const __m256i t2 = _mm256_unpackhi_epi32(a0, a1), t3 = _mm256_unpackhi_epi32(a2, a3);
        v.X[k] = _mm256_unpacklo_epi64(t0, t1);
        v.Y[k] = _mm256_unpackhi_epi64(t0, t1);
        v.Z[k] = _mm256_castsi256_ps(_mm256_unpacklo_epi64(t2, t3));
        const __m256i c = _mm256_unpackhi_epi64(t2, t3);
        v.code = _mm256_or_si256(v.code, c);
        v.codeAnd = _mm256_and_si256(v.codeAnd, c);
    }
    return v;
}

// What binTriangle() would do with each lane: list its fragments here (fast), nothing
// (dropped), or the rest (other, handed to binTriangle()).
struct Classes {
    __m256i area, negative;        // signedArea(), and its sign
    __m256i x0, y0, lastX, lastY;  // pixelBounds(): the first centre and the extents
    __m256i fast;
    int fastBits, otherBits;
};

inline Classes classify(const BinContext& ctx, const Lanes& v) {
    const DrawCall& draw = ctx.draw;
    const __m256i zero = _mm256_setzero_si256();
    auto minmax = [](const __m256i* x, __m256i& lo, __m256i& hi) {
        lo = _mm256_min_epi32(_mm256_min_epi32(x[0], x[1]), x[2]);
        hi = _mm256_max_epi32(_mm256_max_epi32(x[0], x[1]), x[2]);
    };
    __m256i minX, maxX, minY, maxY;
    minmax(v.X, minX, maxX);
    minmax(v.Y, minY, maxY);
    const __m256i small = _mm256_and_si256(
        _mm256_cmpgt_epi32(_mm256_set1_epi32(1 << 14), _mm256_sub_epi32(maxX, minX)),
        _mm256_cmpgt_epi32(_mm256_set1_epi32(1 << 14), _mm256_sub_epi32(maxY, minY)));
    Classes c;
    // signedArea() in 32 bits (exact for small lanes).
    c.area = _mm256_sub_epi32(
        _mm256_mullo_epi32(_mm256_sub_epi32(v.X[1], v.X[0]), _mm256_sub_epi32(v.Y[2], v.Y[0])),
        _mm256_mullo_epi32(_mm256_sub_epi32(v.Y[1], v.Y[0]), _mm256_sub_epi32(v.X[2], v.X[0])));
    // culled(): zero, or the culled winding.
    c.negative = _mm256_cmpgt_epi32(zero, c.area);
    const __m256i front =
        draw.mirrored ? _mm256_xor_si256(c.negative, _mm256_set1_epi32(-1)) : c.negative;
    __m256i culledMask = _mm256_cmpeq_epi32(c.area, zero);
    if (draw.cull == Cull::Back)
        culledMask = _mm256_or_si256(culledMask, _mm256_xor_si256(front, _mm256_set1_epi32(-1)));
    if (draw.cull == Cull::Front) culledMask = _mm256_or_si256(culledMask, front);
    // pixelBounds().
    c.x0 = _mm256_max_epi32(
        zero, _mm256_srai_epi32(_mm256_add_epi32(minX, _mm256_set1_epi32(kSub / 2 - 1)), 8));
    c.y0 = _mm256_max_epi32(
        zero, _mm256_srai_epi32(_mm256_add_epi32(minY, _mm256_set1_epi32(kSub / 2 - 1)), 8));
    const __m256i x1 =
        _mm256_min_epi32(_mm256_set1_epi32(ctx.width - 1),
                         _mm256_srai_epi32(_mm256_sub_epi32(maxX, _mm256_set1_epi32(kSub / 2)), 8));
    const __m256i y1 =
        _mm256_min_epi32(_mm256_set1_epi32(ctx.height - 1),
                         _mm256_srai_epi32(_mm256_sub_epi32(maxY, _mm256_set1_epi32(kSub / 2)), 8));
    c.lastX = _mm256_sub_epi32(x1, c.x0);
    c.lastY = _mm256_sub_epi32(y1, c.y0);
    const __m256i empty =
        _mm256_or_si256(_mm256_cmpgt_epi32(zero, c.lastX), _mm256_cmpgt_epi32(zero, c.lastY));
    const __m256i inside = _mm256_cmpeq_epi32(v.code, zero);
    c.fast = _mm256_andnot_si256(
        _mm256_or_si256(
            _mm256_or_si256(_mm256_cmpgt_epi32(c.lastX, _mm256_set1_epi32(kEightSide - 1)),
                            _mm256_cmpgt_epi32(c.lastY, _mm256_set1_epi32(kEightSide - 1))),
            _mm256_cmpgt_epi32(_mm256_srai_epi32(y1, kBandShift),
                               _mm256_srai_epi32(c.y0, kBandShift))),
        _mm256_and_si256(
            _mm256_and_si256(inside, small),
            _mm256_andnot_si256(_mm256_or_si256(culledMask, empty), _mm256_set1_epi32(-1))));
    // Dropped without a look: culled or empty small lanes inside the planes, and lanes
    // wholly outside one plane (or not finite).
    const __m256i dropped = _mm256_or_si256(
        _mm256_and_si256(_mm256_and_si256(inside, small), _mm256_or_si256(culledMask, empty)),
        _mm256_or_si256(
            _mm256_cmpgt_epi32(v.codeAnd, zero),
            _mm256_cmpgt_epi32(_mm256_and_si256(v.code, _mm256_set1_epi32(kNonFinite)), zero)));
    c.fastBits = _mm256_movemask_ps(_mm256_castsi256_ps(c.fast));
    c.otherBits = ~(c.fastBits | _mm256_movemask_ps(_mm256_castsi256_ps(dropped))) & 0xff;
    return c;
}

// setUp() and edgeFunctions() lane by lane: counter-clockwise on screen (positive area),
// the depth plane, and the edge values at the centre of (x0, y0) with their steps.
struct Edges {
    __m256 dz1, dz2;
    __m256i row[3], stepX[3], stepY[3];
};

inline Edges setUpLanes(const Lanes& v, const Classes& c) {
    const __m256i zero = _mm256_setzero_si256(), one = _mm256_set1_epi32(1);
    const __m256 swapF = _mm256_castsi256_ps(c.negative);
    const __m256i X1 = _mm256_blendv_epi8(v.X[1], v.X[2], c.negative),
                  X2 = _mm256_blendv_epi8(v.X[2], v.X[1], c.negative);
    const __m256i Y1 = _mm256_blendv_epi8(v.Y[1], v.Y[2], c.negative),
                  Y2 = _mm256_blendv_epi8(v.Y[2], v.Y[1], c.negative);
    const __m256 Z1 = _mm256_blendv_ps(v.Z[1], v.Z[2], swapF),
                 Z2 = _mm256_blendv_ps(v.Z[2], v.Z[1], swapF);
    const __m256 invArea =
        _mm256_div_ps(_mm256_set1_ps(1.0f), _mm256_cvtepi32_ps(_mm256_abs_epi32(c.area)));
    Edges e;
    e.dz1 = _mm256_mul_ps(_mm256_sub_ps(Z1, v.Z[0]), invArea);
    e.dz2 = _mm256_mul_ps(_mm256_sub_ps(Z2, v.Z[0]), invArea);
    const __m256i px = _mm256_add_epi32(_mm256_slli_epi32(c.x0, 8), _mm256_set1_epi32(kSub / 2));
    const __m256i py = _mm256_add_epi32(_mm256_slli_epi32(c.y0, 8), _mm256_set1_epi32(kSub / 2));
    const __m256i VX[3] = {v.X[0], X1, X2}, VY[3] = {v.Y[0], Y1, Y2};
    for (int k = 0; k < 3; ++k) {
        const int a = k, b = (k + 1) % 3;
        const __m256i dx = _mm256_sub_epi32(VX[b], VX[a]), dy = _mm256_sub_epi32(VY[b], VY[a]);
        const __m256i topLeft = _mm256_or_si256(
            _mm256_cmpgt_epi32(zero, dy),
            _mm256_and_si256(_mm256_cmpeq_epi32(dy, zero), _mm256_cmpgt_epi32(dx, zero)));
        e.row[k] = _mm256_sub_epi32(_mm256_mullo_epi32(dx, _mm256_sub_epi32(py, VY[a])),
                                    _mm256_mullo_epi32(dy, _mm256_sub_epi32(px, VX[a])));
        e.row[k] = _mm256_sub_epi32(e.row[k], _mm256_andnot_si256(topLeft, one));
        e.stepX[k] = _mm256_slli_epi32(_mm256_sub_epi32(zero, dy), 8);
        e.stepY[k] = _mm256_slli_epi32(dx, 8);
    }
    return e;
}

using Candidates8 = Candidates<8>;

inline void scanCandidates(const BinContext& ctx, size_t t, const Lanes& v, const Classes& c,
                           const Edges& e, Candidates8& out) {
    const int width = ctx.width;
    const __m256i one = _mm256_set1_epi32(1);
    const __m256i word = _mm256_add_epi32(
        _mm256_set1_epi32(static_cast<int>(
            kFragment | static_cast<uint32_t>(t - ctx.chunk.firstTriangle) << kFragmentPixelBits)),
        _mm256_add_epi32(
            _mm256_slli_epi32(_mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7), kFragmentPixelBits),
            _mm256_add_epi32(
                _mm256_mullo_epi32(
                    _mm256_and_si256(c.y0, _mm256_set1_epi32(Rasterizer::kBandHeight - 1)),
                    _mm256_set1_epi32(width)),
                c.x0)));
    // 2 × 2 candidates unless a lane needs 3 × 3 (most shadow-map triangles do not).
    const __m256i wide = _mm256_and_si256(
        c.fast,
        _mm256_or_si256(_mm256_cmpgt_epi32(c.lastX, one), _mm256_cmpgt_epi32(c.lastY, one)));
    const int side = _mm256_movemask_ps(_mm256_castsi256_ps(wide)) ? kEightSide : 2;
    out.count = side * side;
    for (int dy = 0; dy < side; ++dy)
        for (int dx = 0; dx < side; ++dx) {
            const int k = dy * side + dx;
            __m256i edge[3];
            for (int j = 0; j < 3; ++j) {
                edge[j] = e.row[j];
                for (int i = 0; i < dx; ++i) edge[j] = _mm256_add_epi32(edge[j], e.stepX[j]);
                for (int i = 0; i < dy; ++i) edge[j] = _mm256_add_epi32(edge[j], e.stepY[j]);
            }
            __m256i in = _mm256_cmpgt_epi32(
                _mm256_or_si256(_mm256_or_si256(edge[0], edge[1]), edge[2]), _mm256_set1_epi32(-1));
            if (dx)
                in = _mm256_andnot_si256(_mm256_cmpgt_epi32(_mm256_set1_epi32(dx), c.lastX), in);
            if (dy)
                in = _mm256_andnot_si256(_mm256_cmpgt_epi32(_mm256_set1_epi32(dy), c.lastY), in);
            const __m256 z = _mm256_add_ps(
                _mm256_add_ps(v.Z[0], _mm256_mul_ps(_mm256_cvtepi32_ps(edge[2]), e.dz1)),
                _mm256_mul_ps(_mm256_cvtepi32_ps(edge[0]), e.dz2));
            _mm256_store_si256(reinterpret_cast<__m256i*>(out.words[k]),
                               _mm256_add_epi32(word, _mm256_set1_epi32(dy * width + dx)));
            _mm256_store_ps(reinterpret_cast<float*>(out.depths[k]), z);
            out.covered[k] = static_cast<unsigned>(
                _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_and_si256(in, c.fast))));
        }
    // Lanes not on the fast path list nothing (their band is clamped into range: an empty
    // one may lie below the image).
    _mm256_store_si256(
        reinterpret_cast<__m256i*>(out.bandOf),
        _mm256_min_epi32(_mm256_srai_epi32(c.y0, kBandShift), _mm256_set1_epi32(ctx.bands - 1)));
}

// AVX2 has no compress: per 8-bit mask, the indices of its set lanes first, in order.
constexpr std::array<std::array<uint8_t, 8>, 256> kCompressOrder = [] {
    std::array<std::array<uint8_t, 8>, 256> order{};
    for (int mask = 0; mask < 256; ++mask) {
        int n = 0;
        for (int l = 0; l < 8; ++l)
            if (mask & (1 << l)) order[mask][n++] = static_cast<uint8_t>(l);
    }
    return order;
}();

// binSixteen()'s listing of a batch's fragments when its fast lanes all lie in one band,
// with a table's permutation in place of the compress: candidate by candidate, the covered
// lanes' words and depths packed together and interleaved (see bin_avx512.cpp for why the
// order may differ from the triangles'). Returns false, listing nothing, otherwise.
inline bool emitOneBand(BinContext& ctx, const Classes& c, const Candidates8& cand) {
    int band = -1;
    for (unsigned fast = static_cast<unsigned>(c.fastBits); fast; fast &= fast - 1) {
        const int b = cand.bandOf[std::countr_zero(fast)];
        if (band >= 0 && b != band) return false;
        band = b;
    }
    uint32_t* out = ctx.room(band, 2 * 8 * Candidates8::kMax + 16);  // whole-register stores
    size_t m = 0;
    for (int k = 0; k < cand.count; ++k) {
        const __m256i order = _mm256_cvtepu8_epi32(_mm_loadl_epi64(
            reinterpret_cast<const __m128i*>(kCompressOrder[cand.covered[k]].data())));
        const __m256i words = _mm256_permutevar8x32_epi32(
            _mm256_load_si256(reinterpret_cast<const __m256i*>(cand.words[k])), order);
        const __m256i depths = _mm256_permutevar8x32_epi32(
            _mm256_load_si256(reinterpret_cast<const __m256i*>(cand.depths[k])), order);
        const __m256i low = _mm256_unpacklo_epi32(words, depths),
                      high = _mm256_unpackhi_epi32(words, depths);
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + m),
                            _mm256_permute2x128_si256(low, high, 0x20));
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + m + 8),
                            _mm256_permute2x128_si256(low, high, 0x31));
        m += 2 * static_cast<size_t>(std::popcount(cand.covered[k]));
    }
    ctx.count[band] += static_cast<uint32_t>(m);
    return true;
}

// The fast lanes ctx.coarse hides leave the fast path for nothing.
inline void dropOccluded(BinContext& ctx, const Lanes& v, Classes& c) {
    alignas(32) float minZ[8];
    alignas(32) int32_t x0[8], y0[8], lastX[8], lastY[8];
    _mm256_store_ps(minZ, _mm256_min_ps(_mm256_min_ps(v.Z[0], v.Z[1]), v.Z[2]));
    _mm256_store_si256(reinterpret_cast<__m256i*>(x0), c.x0);
    _mm256_store_si256(reinterpret_cast<__m256i*>(y0), c.y0);
    _mm256_store_si256(reinterpret_cast<__m256i*>(lastX), c.lastX);
    _mm256_store_si256(reinterpret_cast<__m256i*>(lastY), c.lastY);
    // binInside()'s test, lane by lane.
    unsigned hidden = 0;
    for (int l = 0; l < 8; ++l)
        if ((c.fastBits >> l) & 1 &&
            ctx.coarse->hides(minZ[l], x0[l], y0[l], x0[l] + lastX[l], y0[l] + lastY[l]))
            hidden |= 1u << l;
    ctx.occluded += static_cast<unsigned>(std::popcount(hidden));
    if (!hidden) return;
    const __m256i bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    const __m256i hiddenMask =
        _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(static_cast<int>(hidden)), bit), bit);
    c.fast = _mm256_andnot_si256(hiddenMask, c.fast);
    c.fastBits &= ~static_cast<int>(hidden);
}

}  // namespace

void binEight(BinContext& ctx, size_t t) {
    const Lanes v = loadLanes(ctx, t);
    Classes c = classify(ctx, v);
    if (ctx.coarse && c.fastBits) dropOccluded(ctx, v, c);
    const unsigned other = static_cast<unsigned>(c.otherBits);
    if (c.fastBits == 0) return finishBatch<8>(ctx, t, other, nullptr);
    const Edges e = setUpLanes(v, c);
    Candidates8 cand;
    scanCandidates(ctx, t, v, c, e, cand);
    ctx.survivors += static_cast<unsigned>(__builtin_popcount(c.fastBits));
    finishBatch<8>(ctx, t, other, emitOneBand(ctx, c, cand) ? nullptr : &cand);
}

}  // namespace toonkit::binning

#endif
