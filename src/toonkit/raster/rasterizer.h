#pragma once
// toonkit's triangle rasterizer: homogeneous clipping, fixed-point edge functions with the
// top-left fill rule (8 sub-pixel bits), a float depth buffer with a LESS test, and screen
// bands of kBandHeight rows rasterized in parallel. The result is that of drawing every
// triangle in submission order, whatever the thread count: where ids are written a depth tie
// goes to the lower id, and ids ascend with submission order (DrawCall::idBase; checked);
// without ids only the nearest depth is kept, which no order changes. So binning may list a
// band's fragments in any order (the 16-wide path lists them candidate by candidate).
//
// Three phases, all parallel: every vertex is projected once, chunks of triangles are culled
// and binned (a 4-byte reference per triangle and band it touches, or the fragments of a
// small one), then each band sets up and scans its triangles and depth-tests the fragments.
// Most triangles of a dense mesh cover one pixel or none, so little more than a reference
// or a fragment is written per triangle.
//
// Draws marked occludedByOthers (outline hulls) are binned and drawn after all the others,
// against the farthest depth of each 8 × 8 tile those drew: what lies wholly behind it is
// dropped unread, by runs of a cluster, sixteen triangles together, or triangle by triangle.
// Their ids come before the others' (they are submitted first), and the same tie rule gives
// the result of submission order. drawBands() hands over the two stages one after the
// other: each band as the other draws left it, then the pixels these draws won.
//
// It writes visibility, not colour: per pixel the depth and the id of the nearest
// triangle. Shading happens afterwards, once per visible pixel, band by band (see
// drawBands() and renderer.h).

#include <cstdint>
#include <functional>
#include <glm/glm.hpp>
#include <span>
#include <utility>
#include <vector>

#include "toonkit/scene/topology.h"
#include "toonkit/util/noinit.h"
#include "toonkit/util/threadpool.h"

namespace toonkit {

enum class Cull { None, Back, Front };

struct DepthTarget {
    int width = 0, height = 0;
    NoInitVector<float> depth;  // window depth in [0, 1]; 1 = far plane / empty
    NoInitVector<uint32_t> id;  // 0 = empty; else DrawCall::idBase + triangle index + 1
    bool writeIds = true;
    // Without ids: per band of kBandHeight rows, 1 where the last draw() left every depth at
    // 1 (no triangle reached it); the next draw() need not clear such a band again. A shadow
    // map of a character over a ground that casts nothing is mostly such bands, rewritten
    // every frame for nothing. Kept while the size is.
    bool keepClearBands = false;
    std::vector<uint8_t> clearBands;
    // With keepClearBands, per kReachRows rows: the columns [reachedLo, reachedHi] where the
    // last draw() left a depth below 1 (lo > hi: none). Every other depth is 1.
    static constexpr int kReachRows = 16;
    std::vector<int> reachedLo, reachedHi;
    // Whether, as far as reachedLo and reachedHi tell, every depth in columns [x0, x1] of
    // rows [y0, y1] (within the target) is 1. False without them.
    bool holdsOne(int x0, int x1, int y0, int y1) const;
    // Sizes the buffers without clearing them: Rasterizer::draw() clears each band of rows
    // on the thread that draws it.
    void reset(int w, int h, bool ids);
};

// Clip positions of vertices [first, first + count) of a draw, into out.
using ClipPositionsFn = std::function<void(size_t first, size_t count, glm::vec4* out)>;
// The caller's own work on vertices [first, first + count) of a draw (DrawCall::beforeProject).
using VertexBlockFn = std::function<void(size_t first, size_t count)>;

// Where a draw's clip-space vertices come from (DrawCall::vertexSource()).
enum class VertexSource {
    Positions,        // positions × clipFromPosition, in the projection phase
    ClipPositions,    // clipPositions, given
    ClipPositionsOf,  // clipPositionsOf(vertexCount vertices), computed a block at a time
};

// Bounds on a draw's triangles by runs of kClusterTriangles, for draws whose vertices come
// from clipPositionsOf (an outline hull): run k's vertices lie within `clusters[k]`'s sphere
// grown by `growth`, in the space `clipFromPosition` maps to clip space, and their clip z is
// then moved by `clipZOffset`. Used with occludedByOthers, to drop whole runs.
struct ClusterSpheres {
    std::span<const TriangleCluster> clusters;
    glm::mat4 clipFromPosition{1.0f};
    float growth = 0, clipZOffset = 0;
};

struct DrawCall {
    // Vertex positions in clip space: `positions` transformed by `clipFromPosition` in the
    // projection phase (nothing stored per vertex), or, when the caller has them,
    // `clipPositions`, one per vertex, or, for outline hulls, `clipPositionsOf` the
    // `vertexCount` vertices, called by the projection phase a block at a time (and for the
    // few vertices a clipped triangle needs again) so that they are never stored.
    std::span<const glm::vec3> positions;
    glm::mat4 clipFromPosition{1.0f};
    std::span<const glm::vec4> clipPositions;
    std::span<const uint32_t> indices;  // three per triangle
    Cull cull = Cull::Back;
    bool mirrored =
        false;  // the object's transform flips handedness: front faces wind the other way
    // Where ids are written, at least the previous draw's idBase plus its triangle count
    // (draws occludedByOthers aside): ties go to the lower id.
    uint32_t idBase = 0;
    // buildTriangleClusters() of `positions` and `indices` (not for clipPositions): runs the
    // rasterizer can prove culled are skipped whole. Empty: every triangle is tested.
    std::span<const TriangleCluster> clusters;
    const ClipPositionsFn* clipPositionsOf = nullptr;  // see positions
    size_t vertexCount = 0;                            // with clipPositionsOf
    // Drawn after every draw of the call without it, against what they drew, with the same
    // result as in submission order: where depths tie, the lower id wins. Its triangles that
    // lie wholly behind that depth (an outline hull's back half, behind its object) are
    // dropped while binning, against the farthest depth of each 8 × 8 pixel tile. Only where
    // ids are written.
    bool occludedByOthers = false;
    ClusterSpheres clusterSpheres;  // with occludedByOthers: runs dropped whole
    // The caller's work on the same vertices (a renderer's per-vertex shading inputs), run on
    // the thread that projects them just before it does, a few thousand at a time: arrays
    // the two both read then come from memory once.
    const VertexBlockFn* beforeProject = nullptr;
    // The index, in the same call, of a draw with as many vertices that reads the same
    // arrays (an outline hull's object): this draw's vertices are projected right after
    // that draw's same ones, on the same thread, while they are in cache. -1: on its own.
    int projectWith = -1;
    // With `clusters`: runVertexStretches() of `indices`, the vertices each run reads. A
    // vertex that only runs proven culled read is then neither projected nor handed to
    // beforeProject. Empty: every vertex is.
    std::span<const RunVertices> runVertices{};

    // The one source this draw gives (the rasterizer refuses a draw that gives two), and
    // how many vertices it has.
    VertexSource vertexSource() const {
        if (clipPositionsOf) return VertexSource::ClipPositionsOf;
        return clipPositions.empty() ? VertexSource::Positions : VertexSource::ClipPositions;
    }
    size_t vertices() const {
        switch (vertexSource()) {
            case VertexSource::ClipPositionsOf:
                return vertexCount;
            case VertexSource::ClipPositions:
                return clipPositions.size();
            case VertexSource::Positions:
                break;
        }
        return positions.size();
    }
};

// Rows [y0, y0 + rows) of a drawBands() image: depth and ids (0 = empty, as DepthTarget)
// of pixel (x, y) at [(y - y0) * width + x]. In the view of what draws occludedByOthers
// changed, kUnchanged is the id of every pixel they did not win: above every id (ids are
// compared as signed 32-bit lanes, so they stay below it).
struct BandView {
    static constexpr uint32_t kUnchanged = 0x7fffffffu;
    int y0, rows, width;
    const float* depth;
    const uint32_t* ids;
};

struct RasterStats {
    uint64_t trianglesIn = 0;
    uint64_t trianglesSetUp = 0;          // after culling and clipping (clipped pieces counted)
    uint64_t trianglesClusterCulled = 0;  // of trianglesIn, skipped with their whole cluster
    uint64_t trianglesOccluded = 0;  // of trianglesIn, behind the tiles' depth (occludedByOthers)
    uint64_t trianglesOccludedWhole = 0;  // of trianglesOccluded, dropped with their whole run
    uint64_t fragmentsTested = 0;
    uint64_t fragmentsWritten = 0;
    double projectMs = 0, binMs = 0, rasterMs = 0;  // wall time of the three phases
};

class Rasterizer {
  public:
    static constexpr int kBandHeight = 32;
    static constexpr int kSubpixelBits = 8;

    explicit Rasterizer(ThreadPool& pool);
    ~Rasterizer();

    // Clears `target` (depth 1, id 0) and draws every call in order into it (depth test
    // LESS, depth written). One draw at a time: the scratch buffers are kept between draws.
    RasterStats draw(std::span<const DrawCall> draws, DepthTarget& target);

    // The same into a width × height image that is never stored whole: each band of rows is
    // handed to `sink` as soon as it is complete, on the thread that drew it (so `sink` must
    // only write what belongs to those rows). The view is valid during the call only.
    // Draws occludedByOthers need `over`: `sink` then sees each band without them, its ids
    // in cache (no frame of ids is kept), and once every band has been through `sink`,
    // `over` sees each band they drew into, the ids of the pixels they won and kUnchanged
    // elsewhere (at most a hull's outline, usually). Ids put together so, `over`'s where
    // they are not kUnchanged, are those draw() gives.
    using BandSink = std::function<void(const BandView&, unsigned thread)>;
    RasterStats drawBands(std::span<const DrawCall> draws, int width, int height,
                          const BandSink& sink, const BandSink* over = nullptr);

    // What binChunk() decides for one triangle of a draw on a width × height target: true
    // when it is culled (or its area is 0), the clip-plane cases aside (false when any vertex
    // is outside a clip plane). And whether the draw's cluster k is skipped whole. For tests.
    static bool triangleCulled(const DrawCall& draw, size_t triangle, int width, int height);
    static bool clusterCulled(const DrawCall& draw, size_t cluster, int width, int height);

    // Sizes, without touching, the width × height depth drawBands() draws into when draws
    // occludedByOthers come later (`staged`), and the projected vertices of draw d for
    // vertices[d] of them (Renderer::reserve()).
    void reserve(int width, int height, bool staged, std::span<const size_t> vertices);

    struct ScreenVertex;
    struct Chunk;
    struct ClusterCuller;
    struct BinScratch;
    struct CoarseDepth;

  private:
    RasterStats run(std::span<const DrawCall> draws, int width, int height, DepthTarget* target,
                    const BandSink* sink, const BandSink* over);

    struct Scratch {  // filled band by band before it is read
        NoInitVector<float> depth;
        NoInitVector<uint32_t> ids;
    };
    static constexpr size_t kNeedBlock = 64;  // vertices, a divisor of projectAll()'s stretches
    void decideRuns(std::span<const DrawCall> draws, int width, int height);
    void projectAll(std::span<const DrawCall> draws, int width, int height);
    std::pair<std::span<Chunk>, size_t> buildChunks(std::span<const DrawCall> draws);
    void binChunks(std::span<Chunk> chunks, int width, int height, int bands,
                   const CoarseDepth* coarse);
    template <bool OverFirstStage>
    void rasterizeBands(std::span<const Chunk> chunks, int width, int height, DepthTarget* target,
                        const BandSink* sink, float* farthestOut, int tilesX, RasterStats& total);
    ThreadPool& pool_;
    std::vector<NoInitVector<ScreenVertex>> screen_;  // per draw call
    std::vector<Chunk> chunks_;
    std::vector<ClusterCuller> cullers_;  // per draw call
    // Per draw call, from decideRuns(): 1 for each run of kClusterTriangles the culler proves
    // culled (empty: every run binned), and with DrawCall::runVertices, per block of
    // kNeedBlock vertices, 1 where a run that is not reads one (empty: every vertex projected).
    std::vector<std::vector<uint8_t>> runCulled_, neededBlocks_;
    std::vector<BinScratch> binScratch_;  // per thread
    std::vector<Scratch> scratch_;        // per thread, for drawBands
    NoInitVector<float> frameDepth_;      // the whole image's, for drawBands with occludedByOthers
    std::vector<float> coarse_;           // per 8 × 8 tile, the farthest depth drawn first
};

}  // namespace toonkit
