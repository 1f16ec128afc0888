#include "toonkit/scene/topology.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <vector>

#include "toonkit/util/threadpool.h"

namespace toonkit {

namespace {

// SplitMix64's finaliser: a bijective 64-bit mix.
inline uint64_t mix(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

inline uint64_t positionHash(const glm::vec3& p) {
    // + 0.0f turns -0 into +0: the same point.
    const uint64_t x = std::bit_cast<uint32_t>(p.x + 0.0f), y = std::bit_cast<uint32_t>(p.y + 0.0f),
                   z = std::bit_cast<uint32_t>(p.z + 0.0f);
    return mix(mix(mix(x) ^ y) ^ z);
}

// The bounds of positions [0, n), a block at a time on the pool.
Bounds boundsOf(std::span<const glm::vec3> positions, ThreadPool* pool) {
    constexpr size_t kBlock = 1 << 16;
    std::vector<Bounds> blocks((positions.size() + kBlock - 1) / kBlock);
    forBlocks(positions.size(), kBlock, pool, [&](size_t first, size_t count) {
        for (size_t v = first; v < first + count; ++v) blocks[first / kBlock].extend(positions[v]);
    });
    Bounds all;
    for (const Bounds& b : blocks) {
        all.extend(b.lo);
        all.extend(b.hi);
    }
    return all;
}

inline uint64_t edgeHash(uint64_t from, uint64_t to) {
    return mix(from * 0x9e3779b97f4a7c15ull + mix(to));
}

}  // namespace

bool isClosedSurface(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
                     ThreadPool* pool) {
    if (indices.size() < 12) return false;  // fewer than 4 triangles close nothing
    constexpr size_t kBlock = 1 << 16;
    std::vector<uint64_t> vertexHash(positions.size());
    forBlocks(positions.size(), kBlock, pool, [&](size_t first, size_t count) {
        for (size_t v = first; v < first + count; ++v) vertexHash[v] = positionHash(positions[v]);
    });
    const size_t triangles = indices.size() / 3;
    struct Sums {
        uint64_t forward = 0, backward = 0;
        bool outOfRange = false;
    };
    std::vector<Sums> sums((triangles + kBlock - 1) / kBlock);
    forBlocks(triangles, kBlock, pool, [&](size_t first, size_t count) {
        Sums s;
        for (size_t t = first; t < first + count; ++t) {
            const uint32_t i[3] = {indices[3 * t], indices[3 * t + 1], indices[3 * t + 2]};
            if (i[0] >= positions.size() || i[1] >= positions.size() || i[2] >= positions.size()) {
                s.outOfRange = true;
                break;
            }
            for (int e = 0; e < 3; ++e) {
                const uint64_t a = vertexHash[i[e]], b = vertexHash[i[(e + 1) % 3]];
                s.forward += edgeHash(a, b);
                s.backward += edgeHash(b, a);
            }
        }
        sums[first / kBlock] = s;
    });
    uint64_t forward = 0, backward = 0;
    for (const Sums& s : sums) {
        if (s.outOfRange) return false;
        forward += s.forward;
        backward += s.backward;
    }
    return forward == backward;
}

std::vector<uint32_t> seamEdges(std::span<const glm::vec3> positions,
                                std::span<const uint32_t> indices, size_t limit, ThreadPool* pool) {
    constexpr size_t kBlock = 1 << 16;
    const size_t triangles = indices.size() / 3, n = positions.size();
    if (triangles < 4) return {};
    // The largest index, a block at a time (a maximum vectorizes; an early exit does not).
    std::vector<uint32_t> blockMax((indices.size() + kBlock - 1) / kBlock, 0);
    forBlocks(indices.size(), kBlock, pool, [&](size_t first, size_t count) {
        uint32_t m = 0;
        for (size_t i = first; i < first + count; ++i) m = std::max(m, indices[i]);
        blockMax[first / kBlock] = m;
    });
    for (uint32_t m : blockMax)
        if (m >= n) return {};
    std::vector<uint64_t> vertexHash(n), mixed(n);
    forBlocks(n, kBlock, pool, [&](size_t first, size_t count) {
        for (size_t v = first; v < first + count; ++v) {
            vertexHash[v] = positionHash(positions[v]);
            mixed[v] = mix(vertexHash[v]);
        }
    });
    // Per vertex, the hash sum of where its edges go less that of where its incoming edges
    // come from: a position is closed when the sum over its vertices is 0 (every edge out of
    // it has a twin into it from the same position). Summed in parts of the triangles, each
    // into its own array, then added up: integer sums, the same in any order. A part a
    // thread, at most four, and no more than 64 MiB of arrays beyond the first (a mesh of
    // tens of millions of vertices is summed in one).
    constexpr size_t kPartBytes = size_t(64) << 20;
    const size_t parts =
        pool ? std::min({size_t(pool->threadCount()), size_t(4),
                         kPartBytes / (sizeof(uint64_t) * std::max<size_t>(n, 1)) + 1})
             : 1;
    std::vector<std::vector<uint64_t>> partial(parts);
    auto scatter = [&](size_t part, unsigned) {
        std::vector<uint64_t>& balance = partial[part];
        balance.assign(n, 0);
        for (size_t t = triangles * part / parts; t < triangles * (part + 1) / parts; ++t) {
            // Edges a→b, b→c, c→a, each adding its end's mix at its start and taking its
            // start's at its end.
            const uint32_t a = indices[t * 3], b = indices[t * 3 + 1], c = indices[t * 3 + 2];
            balance[a] += mixed[b] - mixed[c];
            balance[b] += mixed[c] - mixed[a];
            balance[c] += mixed[a] - mixed[b];
        }
    };
    if (parts > 1)
        pool->parallelFor(parts, scatter);
    else
        scatter(0, 0);
    std::vector<uint64_t>& balance = partial[0];
    if (parts > 1)
        forBlocks(n, kBlock, pool, [&](size_t first, size_t count) {
            for (size_t p = 1; p < parts; ++p)
                for (size_t v = first; v < first + count; ++v) balance[v] += partial[p][v];
        });
    // Only vertices with a non-zero balance can make their position open: sum those by
    // position.
    std::vector<std::pair<uint64_t, uint32_t>> unbalanced;
    for (uint32_t v = 0; v < n; ++v)
        if (balance[v] != 0) unbalanced.push_back({vertexHash[v], v});
    if (unbalanced.empty()) return {};
    std::sort(unbalanced.begin(), unbalanced.end());
    std::vector<uint64_t> openPositions;  // sorted
    for (size_t i = 0; i < unbalanced.size();) {
        size_t j = i;
        uint64_t sum = 0;
        for (; j < unbalanced.size() && unbalanced[j].first == unbalanced[i].first; ++j)
            sum += balance[unbalanced[j].second];
        if (sum != 0) openPositions.push_back(unbalanced[i].first);
        i = j;
    }
    if (openPositions.empty()) return {};  // a hash collision made the sums differ
    // An edge with a closed end has its twin (that end's edges pair up), and so does the
    // twin: only edges between two open positions are left to close.
    // A bit per slot of the hash's top 20 bits rejects almost every vertex before the search.
    std::vector<uint64_t> maybeOpen(1u << 14, 0);
    for (uint64_t h : openPositions) maybeOpen[h >> 50] |= uint64_t(1) << ((h >> 44) & 63);
    std::vector<uint8_t> open(n);
    forBlocks(n, kBlock, pool, [&](size_t first, size_t count) {
        for (size_t v = first; v < first + count; ++v) {
            const uint64_t h = vertexHash[v];
            open[v] = ((maybeOpen[h >> 50] >> ((h >> 44) & 63)) & 1) &&
                      std::binary_search(openPositions.begin(), openPositions.end(), h);
        }
    });
    // The edges between open positions, block by block, then in triangle order.
    std::vector<std::vector<uint32_t>> found((triangles + kBlock - 1) / kBlock);
    forBlocks(triangles, kBlock, pool, [&](size_t first, size_t count) {
        std::vector<uint32_t>& edges = found[first / kBlock];
        for (size_t t = first; t < first + count && edges.size() / 2 <= limit; ++t) {
            const uint32_t v[3] = {indices[t * 3], indices[t * 3 + 1], indices[t * 3 + 2]};
            const uint8_t o[3] = {open[v[0]], open[v[1]], open[v[2]]};
            if (!((o[0] & o[1]) | (o[1] & o[2]) | (o[2] & o[0]))) continue;
            for (int e = 0; e < 3; ++e)
                if (o[e] & o[(e + 1) % 3]) edges.insert(edges.end(), {v[e], v[(e + 1) % 3]});
        }
    });
    size_t total = 0;
    for (const auto& edges : found) total += edges.size() / 2;
    if (total > limit) return {};
    std::vector<uint32_t> edges;
    edges.reserve(2 * total);
    for (const auto& block : found) edges.insert(edges.end(), block.begin(), block.end());
    return edges;
}

namespace {

// Union-find root with path halving.
uint32_t rootOf(std::vector<uint32_t>& parent, uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
}

}  // namespace

std::vector<uint32_t> shadowIndices(std::span<const glm::vec3> positions,
                                    std::span<const uint32_t> indices, ThreadPool* pool) {
    constexpr size_t kBlock = 1 << 16;
    const std::vector<uint32_t> edges = seamEdges(positions, indices, indices.size() / 12, pool);
    if (edges.empty()) return {};
    const Bounds bounds = boundsOf(positions, pool);
    const glm::vec3 lo = bounds.lo, hi = bounds.hi;
    const float extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
    if (!(extent > 0) || !std::isfinite(extent)) return {};
    const float tolerance = std::ldexp(extent, kWeldToleranceExponent);

    // The open vertices, by x; each joins every later one within the tolerance (Chebyshev).
    std::vector<uint32_t> open(edges);
    std::sort(open.begin(), open.end());
    open.erase(std::unique(open.begin(), open.end()), open.end());
    std::sort(open.begin(), open.end(),
              [&](uint32_t a, uint32_t b) { return positions[a].x < positions[b].x; });
    std::vector<uint32_t> parent(open.size());
    for (uint32_t k = 0; k < open.size(); ++k) parent[k] = k;
    for (size_t i = 0; i < open.size(); ++i)
        for (size_t j = i + 1;
             j < open.size() && positions[open[j]].x - positions[open[i]].x <= tolerance; ++j) {
            const glm::vec3 d = glm::abs(positions[open[j]] - positions[open[i]]);
            if (std::max(d.y, d.z) <= tolerance)
                parent[rootOf(parent, static_cast<uint32_t>(j))] =
                    rootOf(parent, static_cast<uint32_t>(i));
        }
    std::vector<uint32_t> representative(positions.size());
    for (uint32_t v = 0; v < positions.size(); ++v) representative[v] = v;
    for (uint32_t k = 0; k < open.size(); ++k) representative[open[k]] = open[rootOf(parent, k)];
    auto welded = [&](uint32_t v) { return representative[v]; };

    // Closed when the open edges, welded, pair up with their reverses (all others already do).
    std::vector<std::pair<uint32_t, uint32_t>> forward, backward;
    for (size_t i = 0; i + 1 < edges.size(); i += 2) {
        const uint32_t a = welded(edges[i]), b = welded(edges[i + 1]);
        if (a == b) continue;  // a triangle's edge welded shut
        forward.push_back({a, b});
        backward.push_back({b, a});
    }
    std::sort(forward.begin(), forward.end());
    std::sort(backward.begin(), backward.end());
    if (forward != backward) return {};
    std::vector<uint32_t> out(indices.size());
    forBlocks(indices.size(), kBlock, pool, [&](size_t first, size_t count) {
        for (size_t i = first; i < first + count; ++i) out[i] = welded(indices[i]);
    });
    return out;
}

namespace {

// Clusters [firstCluster, firstCluster + count) of buildTriangleClusters(). The edges and the
// radius are compared squared and rooted once (sqrt rounds monotonically, so the root of the
// largest square is the largest root: the same bits), and each face's area is kept for the
// cone's spread: a quarter less load time than a root per length (BM_DeriveTopology).
void buildClusters(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
                   size_t firstCluster, size_t count, TriangleCluster* clusters) {
    const size_t triangles = indices.size() / 3;
    constexpr double kUp = 1 + 1e-5, kDown = 1 - 1e-5;
    double area[kClusterTriangles];
    for (size_t k = firstCluster; k < firstCluster + count; ++k) {
        const size_t first = k * kClusterTriangles,
                     last = std::min(triangles, first + kClusterTriangles);
        glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
        glm::dvec3 normalSum(0);
        double minArea = std::numeric_limits<double>::max(), maxEdge2 = 0;
        bool finite = true;
        for (size_t t = first; t < last; ++t) {
            glm::dvec3 p[3];
            for (int i = 0; i < 3; ++i) {
                const uint32_t v = indices[t * 3 + i];
                if (v >= positions.size()) {
                    finite = false;
                    continue;
                }
                p[i] = glm::dvec3(positions[v]);
                finite = finite && std::isfinite(p[i].x) && std::isfinite(p[i].y) &&
                         std::isfinite(p[i].z);
                lo = glm::min(lo, p[i]);
                hi = glm::max(hi, p[i]);
            }
            if (!finite) break;
            const glm::dvec3 n = glm::cross(p[1] - p[0], p[2] - p[0]);
            const double a = glm::length(n);
            area[t - first] = a;
            minArea = std::min(minArea, a);
            maxEdge2 =
                std::max({maxEdge2, glm::dot(p[1] - p[0], p[1] - p[0]),
                          glm::dot(p[2] - p[1], p[2] - p[1]), glm::dot(p[0] - p[2], p[0] - p[2])});
            if (a > 0) normalSum += n / a;
        }
        TriangleCluster& c = clusters[k];
        if (!finite) continue;  // the default: no cone, never culled
        const glm::dvec3 center = (lo + hi) * 0.5;
        double radius2 = 0;
        for (size_t t = first; t < last; ++t)
            for (int i = 0; i < 3; ++i) {
                const glm::dvec3 d = glm::dvec3(positions[indices[t * 3 + i]]) - center;
                radius2 = std::max(radius2, glm::dot(d, d));
            }
        const double radius = std::sqrt(radius2);
        c.center = glm::vec3(center);
        // Rounded outwards to float.
        c.boxMin = glm::vec3(lo - glm::abs(lo) * 1e-6 - 1e-30);
        c.boxMax = glm::vec3(hi + glm::abs(hi) * 1e-6 + 1e-30);
        // The float centre moved from the exact one: the radius covers that too.
        c.radius =
            static_cast<float>((radius + glm::length(glm::dvec3(c.center) - center)) * kUp + 1e-30);
        c.maxEdge = static_cast<float>(std::sqrt(maxEdge2) * kUp);
        c.minDoubleArea = static_cast<float>(minArea * kDown);
        const double sumLength = glm::length(normalSum);
        if (!(minArea > 0) || !(sumLength > 0)) continue;
        const glm::dvec3 axis = normalSum / sumLength;
        double cosSpread = 1;
        for (size_t t = first; t < last; ++t) {
            const glm::dvec3 p0(positions[indices[t * 3]]), p1(positions[indices[t * 3 + 1]]),
                p2(positions[indices[t * 3 + 2]]);
            const glm::dvec3 n = glm::cross(p1 - p0, p2 - p0);
            cosSpread = std::min(cosSpread, glm::dot(n, axis) / area[t - first]);
        }
        cosSpread -= 1e-6;  // the float axis is not the double one
        if (cosSpread <= 0) continue;
        c.axis = glm::vec3(axis);
        c.cosSpread = static_cast<float>(cosSpread * kDown);
        c.sinSpread =
            static_cast<float>(std::min(1.0, std::sqrt(1 - cosSpread * cosSpread) * kUp + 1e-6));
    }
}

}  // namespace

std::vector<TriangleCluster> buildTriangleClusters(std::span<const glm::vec3> positions,
                                                   std::span<const uint32_t> indices,
                                                   ThreadPool* pool) {
    const size_t triangles = indices.size() / 3;
    std::vector<TriangleCluster> clusters((triangles + kClusterTriangles - 1) / kClusterTriangles);
    forBlocks(clusters.size(), 256, pool, [&](size_t first, size_t count) {
        buildClusters(positions, indices, first, count, clusters.data());
    });
    return clusters;
}

namespace {

// Splits [lo, hi] at its middle, each side's least and greatest index: the same loop for one
// range or for several at once, branch-free so that it vectorizes.
RunVertices stretchesOf(std::span<const uint32_t> run) {
    uint32_t lo = UINT32_MAX, hi = 0;
    for (uint32_t v : run) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
    }
    // Halves: those up to the middle and those above it.
    const uint32_t mid = lo + (hi - lo) / 2;
    uint32_t lowHi = lo, highLo = hi;
    // (A mask keeps v or the reduction's identity: loops of min and max that vectorize.)
    auto keep = [](bool in) { return 0u - static_cast<uint32_t>(in); };
    for (uint32_t v : run) {
        lowHi = std::max(lowHi, v & keep(v <= mid));
        highLo = std::min(highLo, v | ~keep(v > mid));
    }
    // Quarters: each half split the same way at its own middle. Their outer ends are the
    // halves'; an empty quarter's inner end stays its half's other end.
    const uint32_t cut0 = lo + (lowHi - lo) / 2, cut2 = highLo + (hi - highLo) / 2;
    uint32_t hi0 = lo, lo1 = lowHi, hi2 = highLo, lo3 = hi;
    for (uint32_t v : run) {
        hi0 = std::max(hi0, v & keep(v <= cut0));
        lo1 = std::min(lo1, v | ~keep((v > cut0) & (v <= mid)));
        hi2 = std::max(hi2, v & keep((v > mid) & (v <= cut2)));
        lo3 = std::min(lo3, v | ~keep(v > cut2));
    }
    RunVertices out;
    auto add = [&out](uint32_t first, uint32_t last) {
        out.first[out.count] = first;
        out.last[out.count] = last;
        ++out.count;
    };
    add(lo, hi0);
    if (lowHi > cut0) add(lo1, lowHi);
    if (highLo > mid) {
        if (highLo <= cut2) add(highLo, hi2);
        if (hi > cut2) add(lo3, hi);
    }
    return out;
}

}  // namespace

std::vector<RunVertices> runVertexStretches(std::span<const uint32_t> indices, ThreadPool* pool) {
    const size_t triangles = indices.size() / 3;
    std::vector<RunVertices> runs((triangles + kClusterTriangles - 1) / kClusterTriangles);
    forBlocks(runs.size(), 1024, pool, [&](size_t first, size_t count) {
        for (size_t k = first; k < first + count; ++k)
            runs[k] = stretchesOf(indices.subspan(
                k * kClusterTriangles * 3,
                std::min(triangles, (k + 1) * kClusterTriangles) * 3 - k * kClusterTriangles * 3));
    });
    return runs;
}

bool runsAreScattered(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
                      ThreadPool* pool) {
    const size_t runs = indices.size() / 3 / kClusterTriangles;
    if (runs < kScatterMinRuns) return false;
    const double meshRadius = boundsOf(positions, pool).radius();
    if (!(meshRadius > 0) || !std::isfinite(meshRadius)) return false;
    const size_t samples = std::min(runs, kScatterSamples);
    double sum = 0;
    for (size_t s = 0; s < samples; ++s) {
        const size_t first = s * runs / samples * kClusterTriangles * 3;
        Bounds run;
        for (size_t i = first; i < first + kClusterTriangles * 3; ++i) {
            if (indices[i] >= positions.size()) return false;
            run.extend(positions[indices[i]]);
        }
        sum += run.radius();
    }
    return sum / static_cast<double>(samples) > 0.25 * meshRadius;
}

namespace {

// Ten bits of x spread to every third bit.
inline uint32_t spreadBits(uint32_t x) {
    x &= 0x3ff;
    x = (x | (x << 16)) & 0x030000ff;
    x = (x | (x << 8)) & 0x0300f00f;
    x = (x | (x << 4)) & 0x030c30c3;
    x = (x | (x << 2)) & 0x09249249;
    return x;
}

// `keys` sorted by their bits [firstBit, firstBit + bits) (bits a multiple of kRadixBits), least
// significant digit first: each pass counts a block's digits, then scatters each block to its own
// offsets, so the sort is stable and the same on any number of threads.
void radixSort(std::vector<uint64_t>& keys, int firstBit, int bits, ThreadPool* pool) {
    constexpr int kRadixBits = 10;
    constexpr size_t kBuckets = size_t{1} << kRadixBits, kBlock = 1 << 16;
    const size_t n = keys.size(), blocks = (n + kBlock - 1) / kBlock;
    std::vector<uint64_t> scratch(n);
    std::vector<uint32_t> offsets(blocks * kBuckets);
    for (int shift = firstBit; shift < firstBit + bits; shift += kRadixBits) {
        forBlocks(n, kBlock, pool, [&](size_t first, size_t count) {
            uint32_t* counts = &offsets[first / kBlock * kBuckets];
            std::fill(counts, counts + kBuckets, 0u);
            for (size_t i = first; i < first + count; ++i)
                ++counts[(keys[i] >> shift) & (kBuckets - 1)];
        });
        uint32_t sum = 0;
        for (size_t d = 0; d < kBuckets; ++d)
            for (size_t b = 0; b < blocks; ++b) {
                const uint32_t c = offsets[b * kBuckets + d];
                offsets[b * kBuckets + d] = sum;
                sum += c;
            }
        forBlocks(n, kBlock, pool, [&](size_t first, size_t count) {
            uint32_t* next = &offsets[first / kBlock * kBuckets];
            for (size_t i = first; i < first + count; ++i)
                scratch[next[(keys[i] >> shift) & (kBuckets - 1)]++] = keys[i];
        });
        keys.swap(scratch);
    }
}

}  // namespace

LocalOrder localOrder(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
                      ThreadPool* pool) {
    LocalOrder out;
    const size_t triangles = indices.size() / 3;
    const Bounds bounds = boundsOf(positions, pool);
    const float extent =
        std::max({bounds.hi.x - bounds.lo.x, bounds.hi.y - bounds.lo.y, bounds.hi.z - bounds.lo.z});
    if (!(extent > 0) || !std::isfinite(extent)) return out;
    for (const uint32_t v : indices)
        if (v >= positions.size()) return out;
    // Each triangle's centroid on a 1024³ grid over the bounds, as a Morton code above its
    // number: sorted, the triangles in Morton order, ties in their order.
    constexpr size_t kBlock = 1 << 16;
    const float scale = 1023.0f / extent;
    std::vector<uint64_t> keys(triangles);
    forBlocks(triangles, kBlock, pool, [&](size_t first, size_t count) {
        for (size_t t = first; t < first + count; ++t) {
            const glm::vec3 c = (positions[indices[3 * t]] + positions[indices[3 * t + 1]] +
                                 positions[indices[3 * t + 2]]) *
                                (1.0f / 3.0f);
            const glm::vec3 q = glm::clamp((c - bounds.lo) * scale + 0.5f, 0.0f, 1023.0f);
            const uint32_t code = spreadBits(static_cast<uint32_t>(q.x)) |
                                  spreadBits(static_cast<uint32_t>(q.y)) << 1 |
                                  spreadBits(static_cast<uint32_t>(q.z)) << 2;
            keys[t] = uint64_t{code} << 32 | t;
        }
    });
    radixSort(keys, 32, 30, pool);
    out.indices.resize(indices.size());
    forBlocks(triangles, kBlock, pool, [&](size_t first, size_t count) {
        for (size_t i = first; i < first + count; ++i) {
            const uint32_t* corner = &indices[3 * (keys[i] & 0xffffffffu)];
            for (int k = 0; k < 3; ++k) out.indices[3 * i + k] = corner[k];
        }
    });
    // Vertices numbered in their order of first use (serial: the one part that is).
    out.newVertexOf.assign(positions.size(), LocalOrder::kUnused);
    uint32_t next = 0;
    for (uint32_t& v : out.indices) {
        uint32_t& renumbered = out.newVertexOf[v];
        if (renumbered == LocalOrder::kUnused) renumbered = next++;
        v = renumbered;
    }
    out.vertexCount = next;
    return out;
}

Bounds boundsOfRuns(std::span<const TriangleCluster> clusters) {
    Bounds b;
    for (const TriangleCluster& c : clusters) {
        if (!(c.radius > 0)) return {};
        b.extend(c.boxMin);
        b.extend(c.boxMax);
    }
    return b;
}

std::optional<glm::dvec4> supportingPlane(std::span<const glm::vec3> positions,
                                          std::span<const uint32_t> indices, const Bounds& bounds) {
    if (bounds.empty()) return {};
    const double extent =
        std::max({double(bounds.hi.x) - bounds.lo.x, double(bounds.hi.y) - bounds.lo.y,
                  double(bounds.hi.z) - bounds.lo.z});
    if (!std::isfinite(extent)) return {};
    auto normalOf = [&](size_t t) {
        const glm::dvec3 a(positions[indices[t]]), b(positions[indices[t + 1]]),
            c(positions[indices[t + 2]]);
        return glm::cross(b - a, c - a);
    };
    // Every vertex within `tolerance` of the plane through vertex `at` with unit `normal`
    // (a NaN distance is not within it).
    auto allWithin = [&](const glm::dvec3& normal, const glm::dvec3& at, double tolerance) {
        const double d = -glm::dot(normal, at);
        return std::all_of(positions.begin(), positions.end(), [&](const glm::vec3& p) {
            return std::abs(glm::dot(normal, glm::dvec3(p)) + d) <= tolerance;
        });
    };
    // A curved mesh fails against its first triangle's plane within a few vertices; only a
    // flat one pays for finding its largest triangle, the best conditioned normal it has.
    size_t largest = indices.size();
    double largestArea = 0;
    for (size_t t = 0; t + 2 < indices.size(); t += 3) {
        const glm::dvec3 n = normalOf(t);
        const double area2 = glm::dot(n, n);
        if (!(area2 > 0)) continue;
        if (largest == indices.size() &&
            !allWithin(n / std::sqrt(area2), positions[indices[t]], 1e-3 * extent))
            return {};
        if (area2 > largestArea) {
            largestArea = area2;
            largest = t;
        }
    }
    if (largest == indices.size()) return {};
    const glm::dvec3 normal = normalOf(largest) / std::sqrt(largestArea);
    const glm::dvec3 at(positions[indices[largest]]);
    if (!allWithin(normal, at, 1e-6 * extent)) return {};
    return glm::dvec4(normal, -glm::dot(normal, at));
}

}  // namespace toonkit
