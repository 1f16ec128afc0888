#pragma once
// Facts about a mesh's surface that let the renderer skip work without changing a pixel.

#include <cstdint>
#include <glm/glm.hpp>
#include <optional>
#include <span>
#include <vector>

#include "toonkit/scene/bounds.h"

namespace toonkit {

class ThreadPool;

// With a `pool`, these functions spread their work over its threads, with the same results
// (sums of integers, minima and maxima, and independent runs, in any order).

// True when every edge has a twin running the other way between the same two positions
// (vertices that share a position count as one, as across a UV seam): a closed,
// consistently wound surface. Along any light ray such a surface is entered through a
// face towards the light before any face away from it, so the shadow pass may cull the
// faces away from the light. O(n), no allocation: the directed edges and their reverses
// are compared as multisets through a 64-bit hash sum, so a false "closed" needs a hash
// collision (about 2^-64 for a mesh that is not).
bool isClosedSurface(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
                     ThreadPool* pool = nullptr);

// For a surface isClosedSurface() finds open: the directed edges (two vertex indices each, in
// winding order) that touch a position the surface does not close around, when there are at
// most `limit` of them; else (or when the surface is closed) none. Every other edge has its
// twin among the other edges, so the surface is closed wherever these edges close up. O(n);
// the few vertices with open edges are sorted.
std::vector<uint32_t> seamEdges(std::span<const glm::vec3> positions,
                                std::span<const uint32_t> indices, size_t limit,
                                ThreadPool* pool = nullptr);

// For a surface isClosedSurface() finds open only because the two sides of its seams are not
// the same bits (a UV sphere whose last column is computed from u = 1, not copied from
// u = 0; Blender's own 708 × 708 UV sphere, whose seam leaves vertices up to 1.5e-5 apart on a
// sphere of radius 1): `indices` with each vertex at an open position (seamEdges()) replaced
// by one representative of the vertices within 2^kWeldToleranceExponent of the bounds' largest
// extent, when that makes the surface closed; else none. The shadow pass draws these indices with
// faces away from the light culled: the seam's sides then share their vertices, as on a welded
// mesh, and no light leaks through a crack. Vertices move by at most the tolerance, far below a
// shadow texel; shading never sees them.
constexpr int kWeldToleranceExponent = -15;  // 2^-15: 1/16 of a 2048² shadow map's texel
std::vector<uint32_t> shadowIndices(std::span<const glm::vec3> positions,
                                    std::span<const uint32_t> indices, ThreadPool* pool = nullptr);

// Bounds of a run of kClusterTriangles consecutive triangles (cluster k holds triangles
// [k · kClusterTriangles, (k + 1) · kClusterTriangles)), from which the rasterizer proves
// that every face of the run is culled by its exact per-triangle test and skips the run
// (see the rasterizer's ClusterCuller). Every value is rounded the safe way: the sphere and
// the edge up, the spread's cosine and the smallest area down.
constexpr size_t kClusterTriangles = 64;
struct TriangleCluster {
    glm::vec3 center{0};
    float radius = 0;  // every vertex of the run within it
    glm::vec3 axis{0};
    float cosSpread = -1,
          sinSpread = 1;      // every unit face normal within this cone; cosSpread <= 0: no cone
    float minDoubleArea = 0;  // the smallest |(p1 - p0) × (p2 - p0)|: 0 when one is degenerate
    float maxEdge = 0;        // the longest edge
    // Every vertex of the run within [boxMin, boxMax] (a run along a UV sphere's ring is far
    // thinner than its sphere).
    glm::vec3 boxMin{0}, boxMax{0};
};
std::vector<TriangleCluster> buildTriangleClusters(std::span<const glm::vec3> positions,
                                                   std::span<const uint32_t> indices,
                                                   ThreadPool* pool = nullptr);

// Whether the runs of kClusterTriangles consecutive triangles are scattered over the mesh, as
// Blender's glTF exporter writes even its own UV sphere (each run's 64 triangles spread over
// the whole sphere): no run can then be culled or hidden whole, and neighbouring pixels read
// vertices far apart. Up to kScatterSamples runs are looked at, evenly spaced: scattered when
// the half-diagonals of their vertices' boxes average more than a quarter of the mesh's. A
// mesh of fewer than kScatterMinRuns runs never is.
constexpr size_t kScatterSamples = 256, kScatterMinRuns = 128;
bool runsAreScattered(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
                      ThreadPool* pool = nullptr);

// The same triangles in an order whose runs are compact: by the Morton order of their
// centroids on a 1024³ grid over the mesh's bounds (as meshoptimizer's spatial sort orders
// them; here on the pool, 17 ms against its 29 for a million triangles), ties in their order, each
// triangle with its corners in their order; and the vertices renumbered in their order of first
// use. Empty for a mesh without extent or with an index out of range.
struct LocalOrder {
    std::vector<uint32_t> indices;      // the triangles in the new order, in new vertex numbers
    std::vector<uint32_t> newVertexOf;  // per vertex: its new number (kUnused: no triangle's)
    size_t vertexCount = 0;             // the vertices some triangle reads
    static constexpr uint32_t kUnused = ~0u;
};
LocalOrder localOrder(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
                      ThreadPool* pool = nullptr);

// The vertices a run of kClusterTriangles reads: every index of its triangles within one of
// its `count` stretches [first[s], last[s]]. A run along a UV sphere's ring reads two, of two
// rings; a run of a mesh put in a local order (localOrder()) reads its own new vertices and
// those it shares with a few runs before it, numbered where those were.
struct RunVertices {
    static constexpr int kMaxStretches = 4;
    uint32_t first[kMaxStretches] = {}, last[kMaxStretches] = {};
    int count = 0;
};
// Per run of `indices`, the index buffer a draw reads (a mesh's, or its shadowIndices()):
// its range split at its middle, each half's from its least index to its greatest, and each
// half split so again.
std::vector<RunVertices> runVertexStretches(std::span<const uint32_t> indices,
                                            ThreadPool* pool = nullptr);

// The union of the runs' boxes, which holds every vertex a triangle reads; empty when there
// are none, or when a run has no bounds (a vertex not finite).
Bounds boundsOfRuns(std::span<const TriangleCluster> clusters);

// The plane every vertex of a flat mesh (a ground, a wall, a card) lies on, as (n, d) with
// |n| = 1 and n·p + d = 0, or nothing: no triangle of non-zero area, a vertex not finite, or
// one farther from the plane of the largest triangle than 1e-6 of the mesh's extent (the
// largest side of `bounds`, a box of `positions`). Such a mesh cannot shadow itself, and
// casts nothing on what lies on the light's side of it.
std::optional<glm::dvec4> supportingPlane(std::span<const glm::vec3> positions,
                                          std::span<const uint32_t> indices, const Bounds& bounds);

}  // namespace toonkit
