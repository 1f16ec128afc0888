// binEight() sixteen triangles at a time, with AVX-512 and mask registers: the same common
// case (every vertex inside the clip planes, under 64 px, not culled, bounds of at most
// kEightSide × kEightSide pixel centres in one band), the same integer and float operations
// lane by lane, so the same fragments and depth bits in the same order; any other lane goes
// through binTriangle(). Built where the build's -march has AVX-512 (x86-64-v4): on CPUs
// that execute 512-bit operations whole (AMD Zen 5, Intel's since Skylake-SP) it bins a
// dense mesh's triangles in fewer instructions than two binEight() calls.
#include "toonkit/raster/binning.h"

#if defined(TOONKIT_BIN_SIXTEEN)
#include <immintrin.h>

// GCC 12's AVX-512 intrinsics pass _mm512_undefined_epi32() as the unused merge source, which
// -Wuninitialized reports once inlined (GCC bug 105593): not a use of anything of ours.
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

namespace toonkit::binning {

namespace {

// The sixteen triangles' vertices, transposed to x, y, z and code across the lanes.
struct Lanes {
    __m512i X[3], Y[3];
    __m512 Z[3];
    __m512i code;     // or of the three outcodes
    __m512i codeAnd;  // and of the three
};

// Each vertex as one 16-byte load: four of them to a register (lanes l, l + 4, l + 8,
// l + 12 in its four 128-bit quarters), then binEight()'s transpose within each quarter.
inline Lanes loadLanes(const BinContext& ctx, size_t t) {
    const uint32_t* idx = &ctx.draw.indices[t * 3];
    static_assert(sizeof(ScreenVertex) == 16);
    Lanes v;
    v.code = _mm512_setzero_si512();
    v.codeAnd = _mm512_set1_epi32(-1);
    for (int k = 0; k < 3; ++k) {
        auto load = [&](int l) {
            return _mm_loadu_si128(reinterpret_cast<const __m128i*>(&ctx.screen[idx[3 * l + k]]));
        };
        auto quarters = [&](int l) {
            const __m256i lo = _mm256_set_m128i(load(l + 4), load(l));
            const __m256i hi = _mm256_set_m128i(load(l + 12), load(l + 8));
            return _mm512_inserti64x4(_mm512_castsi256_si512(lo), hi, 1);
        };
        const __m512i a0 = quarters(0), a1 = quarters(1), a2 = quarters(2), a3 = quarters(3);
        const __m512i t0 = _mm512_unpacklo_epi32(a0, a1), t1 = _mm512_unpacklo_epi32(a2, a3);
        const __m512i t2 = _mm512_unpackhi_epi32(a0, a1), t3 = _mm512_unpackhi_epi32(a2, a3);
        v.X[k] = _mm512_unpacklo_epi64(t0, t1);
        v.Y[k] = _mm512_unpackhi_epi64(t0, t1);
        v.Z[k] = _mm512_castsi512_ps(_mm512_unpacklo_epi64(t2, t3));
        const __m512i c = _mm512_unpackhi_epi64(t2, t3);
        v.code = _mm512_or_si512(v.code, c);
        v.codeAnd = _mm512_and_si512(v.codeAnd, c);
    }
    return v;
}

// What binTriangle() would do with each lane: list its fragments here (fast), nothing
// (dropped), or the rest (other, handed to binTriangle()).
struct Classes {
    __m512i area;                  // signedArea()
    __mmask16 negative;            // its sign
    __m512i x0, y0, lastX, lastY;  // pixelBounds(): the first centre and the extents
    __mmask16 fast, other;
};

inline Classes classify(const BinContext& ctx, const Lanes& v) {
    const DrawCall& draw = ctx.draw;
    const __m512i zero = _mm512_setzero_si512();
    const __m512i minX = _mm512_min_epi32(_mm512_min_epi32(v.X[0], v.X[1]), v.X[2]);
    const __m512i maxX = _mm512_max_epi32(_mm512_max_epi32(v.X[0], v.X[1]), v.X[2]);
    const __m512i minY = _mm512_min_epi32(_mm512_min_epi32(v.Y[0], v.Y[1]), v.Y[2]);
    const __m512i maxY = _mm512_max_epi32(_mm512_max_epi32(v.Y[0], v.Y[1]), v.Y[2]);
    const __m512i kSmall = _mm512_set1_epi32(1 << 14);
    const __mmask16 small = _mm512_cmplt_epi32_mask(_mm512_sub_epi32(maxX, minX), kSmall) &
                            _mm512_cmplt_epi32_mask(_mm512_sub_epi32(maxY, minY), kSmall);
    Classes c;
    // signedArea() in 32 bits (exact for small lanes).
    c.area = _mm512_sub_epi32(
        _mm512_mullo_epi32(_mm512_sub_epi32(v.X[1], v.X[0]), _mm512_sub_epi32(v.Y[2], v.Y[0])),
        _mm512_mullo_epi32(_mm512_sub_epi32(v.Y[1], v.Y[0]), _mm512_sub_epi32(v.X[2], v.X[0])));
    // culled(): zero, or the culled winding.
    c.negative = _mm512_cmplt_epi32_mask(c.area, zero);
    const __mmask16 front = draw.mirrored ? static_cast<__mmask16>(~c.negative) : c.negative;
    __mmask16 culled = _mm512_cmpeq_epi32_mask(c.area, zero);
    if (draw.cull == Cull::Back) culled |= static_cast<__mmask16>(~front);
    if (draw.cull == Cull::Front) culled |= front;
    // pixelBounds().
    c.x0 = _mm512_max_epi32(
        zero, _mm512_srai_epi32(_mm512_add_epi32(minX, _mm512_set1_epi32(kSub / 2 - 1)), 8));
    c.y0 = _mm512_max_epi32(
        zero, _mm512_srai_epi32(_mm512_add_epi32(minY, _mm512_set1_epi32(kSub / 2 - 1)), 8));
    const __m512i x1 =
        _mm512_min_epi32(_mm512_set1_epi32(ctx.width - 1),
                         _mm512_srai_epi32(_mm512_sub_epi32(maxX, _mm512_set1_epi32(kSub / 2)), 8));
    const __m512i y1 =
        _mm512_min_epi32(_mm512_set1_epi32(ctx.height - 1),
                         _mm512_srai_epi32(_mm512_sub_epi32(maxY, _mm512_set1_epi32(kSub / 2)), 8));
    c.lastX = _mm512_sub_epi32(x1, c.x0);
    c.lastY = _mm512_sub_epi32(y1, c.y0);
    const __mmask16 empty =
        _mm512_cmplt_epi32_mask(c.lastX, zero) | _mm512_cmplt_epi32_mask(c.lastY, zero);
    const __mmask16 inside = _mm512_cmpeq_epi32_mask(v.code, zero);
    const __m512i side = _mm512_set1_epi32(kEightSide - 1);
    const __mmask16 oversize = _mm512_cmpgt_epi32_mask(c.lastX, side) |
                               _mm512_cmpgt_epi32_mask(c.lastY, side) |
                               _mm512_cmpgt_epi32_mask(_mm512_srai_epi32(y1, kBandShift),
                                                       _mm512_srai_epi32(c.y0, kBandShift));
    c.fast = inside & small & static_cast<__mmask16>(~(culled | empty | oversize));
    // Dropped without a look: culled or empty small lanes inside the planes, and lanes
    // wholly outside one plane (or not finite).
    const __mmask16 dropped = (inside & small & (culled | empty)) |
                              _mm512_cmpgt_epi32_mask(v.codeAnd, zero) |
                              _mm512_test_epi32_mask(v.code, _mm512_set1_epi32(kNonFinite));
    c.other = static_cast<__mmask16>(~(c.fast | dropped));
    return c;
}

// setUp() and edgeFunctions() lane by lane: counter-clockwise on screen (positive area),
// the depth plane, and the edge values at the centre of (x0, y0) with their steps.
struct Edges {
    __m512 dz1, dz2;
    __m512i row[3], stepX[3], stepY[3];
};

inline Edges setUpLanes(const Lanes& v, const Classes& c) {
    const __m512i zero = _mm512_setzero_si512(), one = _mm512_set1_epi32(1);
    const __mmask16 swap = c.negative;
    const __m512i X1 = _mm512_mask_blend_epi32(swap, v.X[1], v.X[2]),
                  X2 = _mm512_mask_blend_epi32(swap, v.X[2], v.X[1]);
    const __m512i Y1 = _mm512_mask_blend_epi32(swap, v.Y[1], v.Y[2]),
                  Y2 = _mm512_mask_blend_epi32(swap, v.Y[2], v.Y[1]);
    const __m512 Z1 = _mm512_mask_blend_ps(swap, v.Z[1], v.Z[2]),
                 Z2 = _mm512_mask_blend_ps(swap, v.Z[2], v.Z[1]);
    const __m512 invArea =
        _mm512_div_ps(_mm512_set1_ps(1.0f), _mm512_cvtepi32_ps(_mm512_abs_epi32(c.area)));
    Edges e;
    e.dz1 = _mm512_mul_ps(_mm512_sub_ps(Z1, v.Z[0]), invArea);
    e.dz2 = _mm512_mul_ps(_mm512_sub_ps(Z2, v.Z[0]), invArea);
    const __m512i px = _mm512_add_epi32(_mm512_slli_epi32(c.x0, 8), _mm512_set1_epi32(kSub / 2));
    const __m512i py = _mm512_add_epi32(_mm512_slli_epi32(c.y0, 8), _mm512_set1_epi32(kSub / 2));
    const __m512i VX[3] = {v.X[0], X1, X2}, VY[3] = {v.Y[0], Y1, Y2};
    for (int k = 0; k < 3; ++k) {
        const int a = k, b = (k + 1) % 3;
        const __m512i dx = _mm512_sub_epi32(VX[b], VX[a]), dy = _mm512_sub_epi32(VY[b], VY[a]);
        const __mmask16 topLeft =
            _mm512_cmplt_epi32_mask(dy, zero) |
            (_mm512_cmpeq_epi32_mask(dy, zero) & _mm512_cmpgt_epi32_mask(dx, zero));
        e.row[k] = _mm512_sub_epi32(_mm512_mullo_epi32(dx, _mm512_sub_epi32(py, VY[a])),
                                    _mm512_mullo_epi32(dy, _mm512_sub_epi32(px, VX[a])));
        e.row[k] = _mm512_mask_sub_epi32(e.row[k], static_cast<__mmask16>(~topLeft), e.row[k], one);
        e.stepX[k] = _mm512_slli_epi32(_mm512_sub_epi32(zero, dy), 8);
        e.stepY[k] = _mm512_slli_epi32(dx, 8);
    }
    return e;
}

inline void scanCandidates(const BinContext& ctx, size_t t, const Lanes& v, const Classes& c,
                           const Edges& e, Candidates<16>& out) {
    const int width = ctx.width;
    const __m512i one = _mm512_set1_epi32(1);
    const __m512i word = _mm512_add_epi32(
        _mm512_set1_epi32(static_cast<int>(
            kFragment | static_cast<uint32_t>(t - ctx.chunk.firstTriangle) << kFragmentPixelBits)),
        _mm512_add_epi32(
            _mm512_slli_epi32(
                _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                kFragmentPixelBits),
            _mm512_add_epi32(
                _mm512_mullo_epi32(
                    _mm512_and_si512(c.y0, _mm512_set1_epi32(Rasterizer::kBandHeight - 1)),
                    _mm512_set1_epi32(width)),
                c.x0)));
    // 2 × 2 candidates unless a lane needs 3 × 3 (most shadow-map triangles do not).
    const __mmask16 wide =
        c.fast & (_mm512_cmpgt_epi32_mask(c.lastX, one) | _mm512_cmpgt_epi32_mask(c.lastY, one));
    const int side = wide ? kEightSide : 2;
    out.count = side * side;
    for (int dy = 0; dy < side; ++dy)
        for (int dx = 0; dx < side; ++dx) {
            const int k = dy * side + dx;
            __m512i edge[3];
            for (int j = 0; j < 3; ++j) {
                edge[j] = e.row[j];
                for (int i = 0; i < dx; ++i) edge[j] = _mm512_add_epi32(edge[j], e.stepX[j]);
                for (int i = 0; i < dy; ++i) edge[j] = _mm512_add_epi32(edge[j], e.stepY[j]);
            }
            __mmask16 in = c.fast & _mm512_cmpgt_epi32_mask(
                                        _mm512_or_si512(_mm512_or_si512(edge[0], edge[1]), edge[2]),
                                        _mm512_set1_epi32(-1));
            if (dx) in &= _mm512_cmpge_epi32_mask(c.lastX, _mm512_set1_epi32(dx));
            if (dy) in &= _mm512_cmpge_epi32_mask(c.lastY, _mm512_set1_epi32(dy));
            const __m512 z = _mm512_add_ps(
                _mm512_add_ps(v.Z[0], _mm512_mul_ps(_mm512_cvtepi32_ps(edge[2]), e.dz1)),
                _mm512_mul_ps(_mm512_cvtepi32_ps(edge[0]), e.dz2));
            _mm512_store_si512(out.words[k],
                               _mm512_add_epi32(word, _mm512_set1_epi32(dy * width + dx)));
            _mm512_store_ps(out.depths[k], z);
            out.covered[k] = in;
        }
    // Lanes not on the fast path list nothing (their band is clamped into range: an empty
    // one may lie below the image).
    _mm512_store_si512(out.bandOf, _mm512_min_epi32(_mm512_srai_epi32(c.y0, kBandShift),
                                                    _mm512_set1_epi32(ctx.bands - 1)));
}

// The fast lanes' fragments, when they all lie in one band: candidate by candidate, the
// words and depths of the lanes that cover it, compressed together and interleaved. Not in
// triangle order, which the bands' depth test does not need (where ids are written, the lower
// id wins a tie, as in submission order; without them only the nearest depth is kept).
// Returns false, listing nothing, when the lanes span bands.
inline bool emitOneBand(BinContext& ctx, const Classes& c, const Candidates<16>& cand) {
    const __m512i bandOf = _mm512_load_si512(cand.bandOf);
    const int band = _mm512_mask_reduce_min_epi32(c.fast, bandOf);
    if (band != _mm512_mask_reduce_max_epi32(c.fast, bandOf)) return false;
    constexpr int kMax = Candidates<16>::kMax;
    uint32_t* out = ctx.room(band, 2 * 16 * kMax + 32);  // whole-register stores past the end
    const __m512i low = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
    const __m512i high =
        _mm512_setr_epi32(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31);
    size_t m = 0;
    for (int k = 0; k < cand.count; ++k) {
        const __m512i words =
            _mm512_maskz_compress_epi32(cand.covered[k], _mm512_load_si512(cand.words[k]));
        const __m512i depths =
            _mm512_maskz_compress_epi32(cand.covered[k], _mm512_load_si512(cand.depths[k]));
        _mm512_storeu_si512(out + m, _mm512_permutex2var_epi32(words, low, depths));
        _mm512_storeu_si512(out + m + 16, _mm512_permutex2var_epi32(words, high, depths));
        m += 2 * static_cast<size_t>(std::popcount(cand.covered[k]));
    }
    ctx.count[band] += static_cast<uint32_t>(m);
    return true;
}

// The fast lanes ctx.coarse hides leave the fast path for nothing, all of them at once: over
// the union of their bounds and below their nearest depth (a hull's back half mostly lies wholly
// behind its object, sixteen neighbours together). Where that fails the batch is set up and
// scanned all the same, and the bands' depth test drops what is hidden: testing the lanes one
// by one as well dropped 2% of the headline hull's triangles and cost more than it saved (its
// frame 15.9 against 15.8 ms in four paired turns).
inline void dropOccluded(BinContext& ctx, const Lanes& v, Classes& c) {
    const __m512 nearest = _mm512_min_ps(_mm512_min_ps(v.Z[0], v.Z[1]), v.Z[2]);
    const __m512i x1 = _mm512_add_epi32(c.x0, c.lastX), y1 = _mm512_add_epi32(c.y0, c.lastY);
    if (ctx.coarse->hides(
            _mm512_mask_reduce_min_ps(c.fast, nearest), _mm512_mask_reduce_min_epi32(c.fast, c.x0),
            _mm512_mask_reduce_min_epi32(c.fast, c.y0), _mm512_mask_reduce_max_epi32(c.fast, x1),
            _mm512_mask_reduce_max_epi32(c.fast, y1))) {
        ctx.occluded += static_cast<unsigned>(std::popcount(static_cast<unsigned>(c.fast)));
        c.fast = 0;
    }
}

}  // namespace

void binSixteen(BinContext& ctx, size_t t) {
    const Lanes v = loadLanes(ctx, t);
    Classes c = classify(ctx, v);
    if (ctx.coarse && c.fast) dropOccluded(ctx, v, c);
    if (c.fast == 0) return finishBatch<16>(ctx, t, c.other, nullptr);
    const Edges e = setUpLanes(v, c);
    Candidates<16> cand;
    scanCandidates(ctx, t, v, c, e, cand);
    ctx.survivors += static_cast<unsigned>(std::popcount(static_cast<unsigned>(c.fast)));
    finishBatch<16>(ctx, t, c.other, emitOneBand(ctx, c, cand) ? nullptr : &cand);
}

}  // namespace toonkit::binning

#endif
