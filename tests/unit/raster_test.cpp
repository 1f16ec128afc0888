#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <random>
#include <sstream>

#include "ball_scene.h"
#include "test_paths.h"
#include "toonkit/material/io.h"
#include "toonkit/raster/rasterizer.h"
#include "toonkit/raster/renderer.h"
#include "toonkit/scene/frame.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/topology.h"

using namespace toonkit;

namespace {

// Clip position of a raster-space point (pixels, y down) at depth z (NDC) on a W×H target.
glm::vec4 clipAt(float px, float py, float z, int W, int H, float w = 1) {
    return glm::vec4((px / W * 2 - 1) * w, (1 - py / H * 2) * w, z * w, w);
}

struct Fixture {
    ThreadPool pool{2};
    Rasterizer raster{pool};
    DepthTarget target;
    std::vector<glm::vec4> clip;
    std::vector<uint32_t> idx;
    void run(int W, int H, Cull cull = Cull::None) {
        target.reset(W, H, true);
        DrawCall d{{}, glm::mat4(1.0f), clip, idx, cull, false, 0};
        raster.draw(std::span<const DrawCall>(&d, 1), target);
    }
    int covered(uint32_t id) const {
        int n = 0;
        for (uint32_t v : target.id) n += v == id;
        return n;
    }
};

}  // namespace

TEST(Raster, RightTriangleCoversItsPixelCentres) {
    Fixture f;
    // Legs of 10 px from (2, 2): centres (x+0.5, y+0.5) with x' + y' < 10 inside, on the
    // hypotenuse only if top-left. Count by brute force with the same rule.
    f.clip = {clipAt(2, 2, 0, 32, 32), clipAt(2, 12, 0, 32, 32), clipAt(12, 2, 0, 32, 32)};
    f.idx = {0, 1, 2};
    f.run(32, 32);
    int expect = 0;
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) {
            float u = x + 0.5f - 2, v = y + 0.5f - 2;
            expect += u > 0 && v > 0 && u + v < 10;
        }
    EXPECT_EQ(f.covered(1), expect);
    EXPECT_EQ(f.target.id[3 * 32 + 3], 1u);
    EXPECT_EQ(f.target.id[20 * 32 + 20], 0u);
}

// Coverage of random triangles, from sub-pixel slivers to triangles larger than the image
// (so both the 8-wide small-triangle path and the exact span path), against a brute-force
// evaluation of the edge functions with the top-left rule at every pixel centre. Vertices
// sit on the 1/256 px grid (a power-of-two image keeps that exact through clip space), and
// half of them on pixel-centre lines, where the fill rule decides.
TEST(Raster, CoverageMatchesBruteForceForEveryTriangleSize) {
    constexpr int W = 256, H = 128;
    std::mt19937 rng(11);
    Fixture f;
    int checked = 0, coveredTotal = 0;
    for (int trial = 0; trial < 400; ++trial) {
        const float scale =
            std::pow(2.0f, std::uniform_real_distribution<float>(-1, 9)(rng));  // 0.5 to 512 px
        std::uniform_real_distribution<float> centre(-20, W + 20), offset(-scale, scale);
        const float cx = centre(rng), cy = centre(rng) * H / W;
        int64_t X[3], Y[3];
        for (int k = 0; k < 3; ++k) {
            // Inside the guard band (4× the image), where nothing is clipped: clipping adds
            // vertices off the 1/256 grid, which the brute force would not reproduce.
            float px = std::clamp(cx + offset(rng), -1.4f * W, 2.4f * W),
                  py = std::clamp(cy + offset(rng), -1.4f * H, 2.4f * H);
            if (trial % 2) {  // on the lines through pixel centres
                px = std::floor(px) + 0.5f;
                py = std::floor(py) + 0.5f;
            }
            X[k] = std::llround(px * 256);
            Y[k] = std::llround(py * 256);
        }
        f.clip.clear();
        for (int k = 0; k < 3; ++k)
            f.clip.push_back(clipAt(X[k] / 256.0f, Y[k] / 256.0f, 0.5f, W, H));
        f.idx = {0, 1, 2};
        f.run(W, H);
        int64_t area = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0]);
        if (area == 0) {
            EXPECT_EQ(f.covered(1), 0);
            continue;
        }
        if (area < 0) {
            std::swap(X[1], X[2]);
            std::swap(Y[1], Y[2]);
        }
        int mismatches = 0;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const int64_t px = int64_t(x) * 256 + 128, py = int64_t(y) * 256 + 128;
                bool inside = true;
                for (int e = 0; e < 3; ++e) {
                    const int a = e, b = (e + 1) % 3;
                    const int64_t dx = X[b] - X[a], dy = Y[b] - Y[a];
                    const int64_t E = dx * (py - Y[a]) - dy * (px - X[a]);
                    const bool topLeft = dy < 0 || (dy == 0 && dx > 0);
                    inside = inside && (topLeft ? E >= 0 : E > 0);
                }
                const bool drawn = f.target.id[static_cast<size_t>(y) * W + x] == 1u;
                mismatches += inside != drawn;
                coveredTotal += inside;
            }
        EXPECT_EQ(mismatches, 0) << "trial " << trial << " scale " << scale;
        ++checked;
    }
    EXPECT_GT(checked, 350);  // the rest are degenerate: three vertices snapped onto one line
    EXPECT_GT(coveredTotal, 100000);  // the large triangles really were large
}

// Thousands of small triangles, as a dense mesh gives the binning's 8- and 16-wide paths
// (those take runs of triangles, never one alone): sub-pixel to a few pixels, overlapping
// their neighbours in submission order, across band
// boundaries and the image's edges, both windings. Every pixel must hold the nearest triangle
// whose edge functions pass there by the top-left rule, as a brute-force evaluation finds,
// with back faces culled or not: at distinct depths, and all at one depth, where every
// overlap is a tie that submission order decides (the first triangle keeps the pixel).
TEST(Raster, ManySmallTrianglesMatchBruteForce) {
    constexpr int W = 128, H = 128, kTriangles = 8000;
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> centreX(-4, W + 4), centreY(-4, H + 4), size(0.3f, 4);
    std::vector<std::array<int64_t, 6>> tri;  // X0, Y0, X1, Y1, X2, Y2 in 1/256 px
    Fixture f;
    float groupX = 0, groupY = 0;
    for (int i = 0; i < kTriangles; ++i) {
        // In groups of 16 a few pixels apart, as a mesh's neighbouring triangles come: a wide
        // path's lanes then overlap one another, mostly within one band.
        if (i % 16 == 0) {
            groupX = centreX(rng);
            groupY = centreY(rng);
        }
        std::uniform_real_distribution<float> jitter(-3, 3);
        const float cx = groupX + jitter(rng), cy = groupY + jitter(rng), s = size(rng);
        std::uniform_real_distribution<float> offset(-s, s);
        std::array<int64_t, 6> t;
        for (int k = 0; k < 3; ++k) {
            float px = cx + offset(rng), py = cy + offset(rng);
            if (i % 3 == 0) {  // on the lines through pixel centres, where the fill rule decides
                px = std::floor(px) + 0.5f;
                py = std::floor(py) + 0.5f;
            }
            t[2 * k] = std::llround(px * 256);
            t[2 * k + 1] = std::llround(py * 256);
        }
        tri.push_back(t);
        for (int k = 0; k < 3; ++k) f.idx.push_back(static_cast<uint32_t>(3 * i + k));
    }
    for (const bool oneDepth : {false, true}) {
        // Distinct depths in a shuffled order, so that submission order does not decide.
        std::vector<float> ndcZ;
        f.clip.clear();
        for (int i = 0; i < kTriangles; ++i) {
            ndcZ.push_back(oneDepth
                               ? 0.25f
                               : -0.8f + 1.6f * static_cast<float>((i * 2654435761u) % kTriangles) /
                                             kTriangles);
            for (int k = 0; k < 3; ++k)
                f.clip.push_back(
                    clipAt(tri[i][2 * k] / 256.0f, tri[i][2 * k + 1] / 256.0f, ndcZ.back(), W, H));
        }
        for (const Cull cull : {Cull::None, Cull::Back}) {
            f.run(W, H, cull);
            std::vector<uint32_t> want(static_cast<size_t>(W) * H, 0);
            std::vector<float> nearest(want.size(), 2.0f);
            std::vector<int> layers(want.size(), 0);
            for (int i = 0; i < kTriangles; ++i) {
                int64_t X[3] = {tri[i][0], tri[i][2], tri[i][4]},
                        Y[3] = {tri[i][1], tri[i][3], tri[i][5]};
                const int64_t area = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0]);
                if (area == 0 || (cull == Cull::Back && area > 0))
                    continue;  // front: negative, y down
                if (area < 0) {
                    std::swap(X[1], X[2]);
                    std::swap(Y[1], Y[2]);
                }
                for (int y = 0; y < H; ++y)
                    for (int x = 0; x < W; ++x) {
                        const int64_t px = int64_t(x) * 256 + 128, py = int64_t(y) * 256 + 128;
                        bool inside = true;
                        for (int e = 0; e < 3 && inside; ++e) {
                            const int a = e, b = (e + 1) % 3;
                            const int64_t dx = X[b] - X[a], dy = Y[b] - Y[a];
                            const int64_t E = dx * (py - Y[a]) - dy * (px - X[a]);
                            const bool topLeft = dy < 0 || (dy == 0 && dx > 0);
                            inside = topLeft ? E >= 0 : E > 0;
                        }
                        const size_t p = static_cast<size_t>(y) * W + x;
                        layers[p] += inside;
                        if (inside && ndcZ[i] < nearest[p]) {
                            nearest[p] = ndcZ[i];
                            want[p] = static_cast<uint32_t>(i) + 1;
                        }
                    }
            }
            int mismatches = 0, covered = 0, contested = 0;
            for (size_t p = 0; p < want.size(); ++p) {
                mismatches += f.target.id[p] != want[p];
                covered += layers[p] > 0;
                contested += layers[p] > 1;
            }
            EXPECT_EQ(mismatches, 0) << (cull == Cull::Back ? "back faces culled" : "no culling")
                                     << (oneDepth ? ", one depth" : ", distinct depths");
            // Dense enough that the depth test decides between triangles at many pixels.
            EXPECT_GT(covered, W * H / 5);
            EXPECT_GT(contested, W * H / 20);
        }
    }
}

TEST(Raster, SharedEdgeIsDrawnExactlyOnce) {
    // A square split along its diagonal, corners on pixel centres: every centre on the
    // shared edge and the square's edges belongs to exactly one triangle.
    ThreadPool pool(1);
    Rasterizer raster(pool);
    const int W = 16;
    std::vector<glm::vec4> clip = {clipAt(2.5f, 2.5f, 0, W, W), clipAt(2.5f, 12.5f, 0, W, W),
                                   clipAt(12.5f, 12.5f, 0, W, W), clipAt(12.5f, 2.5f, 0, W, W)};
    std::vector<int> hits(W * W, 0);
    for (auto tri : {std::vector<uint32_t>{0, 1, 2}, std::vector<uint32_t>{0, 2, 3}}) {
        DepthTarget t;
        t.reset(W, W, true);
        DrawCall d{{}, glm::mat4(1.0f), clip, tri, Cull::None, false, 0};
        raster.draw(std::span<const DrawCall>(&d, 1), t);
        for (int i = 0; i < W * W; ++i) hits[i] += t.id[i] != 0;
    }
    int total = 0;
    for (int i = 0; i < W * W; ++i) {
        EXPECT_LE(hits[i], 1) << "pixel " << i % W << "," << i / W << " drawn twice";
        total += hits[i];
    }
    // Top-left rule on a 10×10 square with centres on its border: left and top edges in.
    EXPECT_EQ(total, 100);
}

TEST(Raster, FanAroundAVertexIsWatertight) {
    // Eight triangles around a centre at odd sub-pixel positions: no gaps, no overlaps.
    ThreadPool pool(1);
    Rasterizer raster(pool);
    const int W = 40;
    std::vector<glm::vec4> clip = {clipAt(20.3f, 19.7f, 0, W, W)};
    for (int i = 0; i < 8; ++i) {
        float a = i * glm::pi<float>() / 4 + 0.1f;
        clip.push_back(clipAt(20.3f + 15.2f * std::cos(a), 19.7f + 14.9f * std::sin(a), 0, W, W));
    }
    std::vector<int> hits(W * W, 0);
    for (uint32_t i = 0; i < 8; ++i) {
        std::vector<uint32_t> tri = {0, 1 + i, 1 + (i + 1) % 8};
        DepthTarget t;
        t.reset(W, W, true);
        DrawCall d{{}, glm::mat4(1.0f), clip, tri, Cull::None, false, 0};
        raster.draw(std::span<const DrawCall>(&d, 1), t);
        for (int p = 0; p < W * W; ++p) hits[p] += t.id[p] != 0;
    }
    for (int p = 0; p < W * W; ++p) EXPECT_LE(hits[p], 1);
    for (int y = 15; y < 25; ++y)
        for (int x = 15; x < 25; ++x) EXPECT_EQ(hits[y * W + x], 1) << x << "," << y;
}

TEST(Raster, DepthTestKeepsNearestWhateverTheOrder) {
    for (bool nearFirst : {true, false}) {
        Fixture f;
        float zNear = -0.5f, zFar = 0.5f;
        float z0 = nearFirst ? zNear : zFar, z1 = nearFirst ? zFar : zNear;
        f.clip = {clipAt(0, 0, z0, 8, 8), clipAt(0, 16, z0, 8, 8), clipAt(16, 0, z0, 8, 8),
                  clipAt(0, 0, z1, 8, 8), clipAt(0, 16, z1, 8, 8), clipAt(16, 0, z1, 8, 8)};
        f.idx = {0, 1, 2, 3, 4, 5};
        f.run(8, 8);
        EXPECT_EQ(f.target.id[0], nearFirst ? 1u : 2u);
        EXPECT_NEAR(f.target.depth[0], 0.25f, 1e-6f);  // NDC −0.5 → window 0.25
    }
}

// The tie rule (the lower id) is submission order only while ids ascend with it: a draw
// whose ids come before the previous draw's is refused, where ids are written.
TEST(Raster, RefusesDrawsWhoseIdsDoNotAscend) {
    ThreadPool pool{2};
    Rasterizer raster{pool};
    const std::vector<glm::vec4> clip = {clipAt(0, 0, 0, 8, 8), clipAt(0, 8, 0, 8, 8),
                                         clipAt(8, 0, 0, 8, 8)};
    const std::vector<uint32_t> idx = {0, 1, 2};
    DrawCall first{{}, glm::mat4(1.0f), clip, idx, Cull::None, false, 10};
    DrawCall second = first;
    second.idBase = 5;  // before the first draw's
    const DrawCall draws[2] = {first, second};
    DepthTarget target;
    target.reset(8, 8, true);
    EXPECT_THROW(raster.draw(draws, target), std::logic_error);
    second.idBase = 11;
    const DrawCall ascending[2] = {first, second};
    EXPECT_NO_THROW(raster.draw(ascending, target));
    target.reset(8, 8, false);  // without ids, nothing to tie-break
    EXPECT_NO_THROW(raster.draw(draws, target));
}

// A draw projected with another (DrawCall::projectWith) and the caller's work run as its
// leader is projected (DrawCall::beforeProject): the same depth and ids as each projected on
// its own; the work covers every vertex exactly once; a draw that cannot follow is refused.
TEST(Raster, DrawsProjectedTogetherDrawTheSameAndRunTheWorkOnce) {
    ThreadPool pool{2};
    Rasterizer raster{pool};
    const MeshData sphere = makeUvSphere(1.0f, 160, 120);  // 19k vertices: several stretches
    const size_t n = sphere.positions.size();
    const int W = 160, H = 120;
    const glm::mat4 clipFromPosition =
        glm::perspective(0.8f, float(W) / H, 0.1f, 10.0f) *
        glm::lookAt(glm::vec3(0.3f, 0.4f, 3.0f), glm::vec3(0.0f), glm::vec3(0, 1, 0));
    // A hull-like second draw: the same vertices moved out along their normals, front faces
    // culled, its clip positions computed a block at a time.
    const ClipPositionsFn grown = [&](size_t first, size_t count, glm::vec4* out) {
        for (size_t i = 0; i < count; ++i)
            out[i] = clipFromPosition *
                     glm::vec4(sphere.positions[first + i] + 0.05f * sphere.normals[first + i], 1);
    };
    std::vector<int> visits(n, 0);
    const VertexBlockFn work = [&](size_t first, size_t count) {
        for (size_t i = first; i < first + count; ++i) ++visits[i];  // stretches never overlap
    };
    const uint32_t triangles = static_cast<uint32_t>(sphere.indices.size() / 3);
    DrawCall object{sphere.positions, clipFromPosition, {}, sphere.indices, Cull::Back, false,
                    triangles};
    DrawCall hull{{}, glm::mat4(1.0f), {}, sphere.indices, Cull::Front, false, 0, {}, &grown, n};
    auto draw = [&](const DrawCall& first, const DrawCall& second) {
        const DrawCall draws[2] = {first, second};
        DepthTarget target;
        target.reset(W, H, true);
        raster.draw(draws, target);
        return target;
    };
    const DepthTarget apart = draw(hull, object);
    DrawCall leader = object, follower = hull;
    leader.beforeProject = &work;
    follower.projectWith = 1;
    const DepthTarget together = draw(follower, leader);
    EXPECT_EQ(together.depth, apart.depth);
    EXPECT_EQ(together.id, apart.id);
    EXPECT_EQ(std::count(visits.begin(), visits.end(), 1), static_cast<long>(n));
    size_t drawn = 0;
    for (uint32_t id : apart.id) drawn += id > triangles;
    EXPECT_GT(drawn, size_t(W * H / 8));  // the object's front, over the hull's back
    // A follower with another vertex count, of itself, or of a follower is refused.
    DrawCall shorter = follower;
    shorter.vertexCount = n - 1;
    DrawCall self = follower;
    self.projectWith = 0;
    DrawCall chained = leader;
    chained.beforeProject = nullptr;
    chained.projectWith = 0;
    for (const DrawCall& bad : {shorter, self}) {
        const DrawCall draws[2] = {bad, leader};
        DepthTarget target;
        target.reset(W, H, true);
        EXPECT_THROW(raster.draw(draws, target), std::logic_error);
    }
    const DrawCall chain[2] = {follower, chained};
    DepthTarget target;
    target.reset(W, H, true);
    EXPECT_THROW(raster.draw(chain, target), std::logic_error);
}

TEST(Raster, BackFacesAreCulled) {
    Fixture f;
    // Counter-clockwise in NDC (y up) is front: in raster terms (0,0) → (0,8) → (8,0) is
    // clockwise on screen, i.e. counter-clockwise with y up.
    f.clip = {clipAt(0, 0, 0, 8, 8), clipAt(0, 8, 0, 8, 8), clipAt(8, 0, 0, 8, 8)};
    f.idx = {0, 1, 2};
    f.run(8, 8, Cull::Back);
    EXPECT_GT(f.covered(1), 0);
    f.idx = {0, 2, 1};
    f.run(8, 8, Cull::Back);
    EXPECT_EQ(f.covered(1), 0);
    f.run(8, 8, Cull::Front);
    EXPECT_GT(f.covered(1), 0);
}

TEST(Raster, TriangleCrossingTheNearPlaneIsClipped) {
    Fixture f;
    glm::mat4 proj = glm::perspective(glm::radians(90.0f), 1.0f, 0.1f, 10.0f);
    // A floor quad running from behind the camera to far in front.
    f.clip = {proj * glm::vec4(-1, -1, 1, 1), proj * glm::vec4(1, -1, 1, 1),
              proj * glm::vec4(1, -1, -9, 1), proj * glm::vec4(-1, -1, -9, 1)};
    f.idx = {0, 1, 2, 0, 2, 3};
    f.run(32, 32);
    // The lower half of the image sees the floor; the upper half does not.
    EXPECT_NE(f.target.id[31 * 32 + 16], 0u);
    EXPECT_EQ(f.target.id[2 * 32 + 16], 0u);
    for (float d : f.target.depth) EXPECT_TRUE(d >= 0 && d <= 1);
}

TEST(Raster, PerspectiveCorrectBarycentrics) {
    glm::mat4 proj = glm::perspective(glm::radians(60.0f), 1.0f, 0.1f, 100.0f);
    glm::vec3 p0(-1, -1, -2), p1(1, -1, -10), p2(0, 1, -6);
    glm::vec4 c0 = proj * glm::vec4(p0, 1), c1 = proj * glm::vec4(p1, 1),
              c2 = proj * glm::vec4(p2, 1);
    // A point on the triangle with known barycentrics, projected, must give them back.
    glm::vec3 want(0.2f, 0.5f, 0.3f);
    glm::vec3 p = want.x * p0 + want.y * p1 + want.z * p2;
    glm::vec4 c = proj * glm::vec4(p, 1);
    glm::vec3 got = perspectiveBarycentrics(c0, c1, c2, glm::vec2(c) / c.w);
    EXPECT_NEAR(got.x, want.x, 1e-5f);
    EXPECT_NEAR(got.y, want.y, 1e-5f);
    EXPECT_NEAR(got.z, want.z, 1e-5f);
    // Screen-space (affine) interpolation would be wrong here: check the test can tell.
    glm::vec2 s0 = glm::vec2(c0) / c0.w, s1 = glm::vec2(c1) / c1.w, s2 = glm::vec2(c2) / c2.w,
              s = glm::vec2(c) / c.w;
    float area = (s1.x - s0.x) * (s2.y - s0.y) - (s1.y - s0.y) * (s2.x - s0.x);
    float affine0 = ((s1.x - s.x) * (s2.y - s.y) - (s1.y - s.y) * (s2.x - s.x)) / area;
    EXPECT_GT(std::abs(affine0 - want.x), 0.05f);
}

TEST(Renderer, OutputIsIdenticalForOneAndTwoThreads) {
    TempDir dir;
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 40, 24), makePlane(3), makeIcosahedron(0.5f)};
    d.nodes = {{"S", 0, "A", {1, 0.5f, 0.2f, 1}, {0, 1, 0}},
               {"G", 1, "B", {0.3f, 0.6f, 0.3f, 1}},
               {"I", 2, "A", {1, 1, 1, 1}, {1.2f, 0.5f, 0.5f}}};
    d.camera = GltfDoc::CameraNode{{2, 2, 4}, {0, 0.8f, 0}, 0.8f, 0.1f, 30.0f};
    d.light = GltfDoc::LightNode{glm::normalize(glm::vec3(0.4f, 1, 0.3f))};
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = loadGltfScene(dir / "s.gltf", {}, diag);
    auto mats = bindMaterials(s, {}, diag);
    for (auto& m : mats) {
        m.enableOutline = true;
        m.outlineSize = 0.03f;
        m.enableSpecular = m.enableRim = true;
        m.ambientColor = glm::vec4(0.1f, 0.1f, 0.1f, 1);
        m.shadowThreshold = 0.3f;  // at T = 0 shadowed areas sit mid-ramp (d = 0)
    }
    RenderOptions o;
    o.width = 200;
    o.height = 150;
    o.shadowMapSize = 512;
    ThreadPool one(1), two(2);
    Image a = Renderer(one).render(s, mats, o), b = Renderer(two).render(s, mats, o);
    EXPECT_EQ(a.rgba, b.rgba);
    // And something was drawn: shadow (ambient only) and lit pixels both present.
    int lit = 0, dark = 0;
    for (size_t i = 0; i < a.rgba.size(); i += 4) {
        lit += a.rgba[i] > 0.5f;
        dark += a.rgba[i] > 0.05f && a.rgba[i] < 0.15f;
    }
    EXPECT_GT(lit, 1000);
    EXPECT_GT(dark, 100);

    // Labels (what validate's per-region judgement reads): each pixel's material slot and
    // band, the same for one and two threads. Outline colours no shading gives (red and blue
    // 0, under an ambient of 0.1) tell the pixels a hull won, which the outline stage
    // repaints after the toon pass shaded and labelled them.
    {
        auto outlined = mats;
        const glm::vec3 outlineRgb[2] = {{0, 1, 0}, {0, 0.5f, 0}};
        for (size_t k = 0; k < outlined.size(); ++k)
            outlined[k].outlineColor = glm::vec4(outlineRgb[k], 1);
        std::vector<uint32_t> labels1, labels2;
        RenderOptions lo = o;
        lo.labels = &labels1;
        const Image img = Renderer(one).render(s, outlined, lo);
        lo.labels = &labels2;
        (void)Renderer(two).render(s, outlined, lo);
        EXPECT_EQ(labels1, labels2);
        ASSERT_EQ(labels1.size(), size_t(o.width) * o.height);
        std::array<int, 2> outlinePixels{}, toonPixels{};
        int mislabelled = 0;
        for (size_t p = 0; p < labels1.size(); ++p) {
            const float* c = &img.rgba[4 * p];
            const uint32_t label = labels1[p];
            if (label == 0) {
                mislabelled += c[3] != 0;  // the background, alpha 0
                continue;
            }
            const int slot = labelSlot(label);
            ASSERT_TRUE(slot == 0 || slot == 1) << label;
            const glm::vec3 rgb(c[0], c[1], c[2]);
            const bool outlineColour = rgb == outlineRgb[0] || rgb == outlineRgb[1];
            if (labelBand(label) == ToonBand::Outline) {
                ++outlinePixels[slot];
                mislabelled += rgb != outlineRgb[slot];
            } else {
                ++toonPixels[slot];
                mislabelled += outlineColour || labelBand(label) > ToonBand::Rim;
            }
        }
        EXPECT_EQ(mislabelled, 0);
        const int sphereSlot = s.materialSlots[0].name == "A" ? 0 : 1;
        EXPECT_GT(outlinePixels[sphereSlot], 200);
        EXPECT_GT(toonPixels[0], 1000);
        EXPECT_GT(toonPixels[1], 1000);
    }

    // The 8-bit path (what `toonkit render` uses for .png) stores quantize8 of the same
    // pixels, without and with supersampling.
    for (int samples : {1, 4}) {
        o.samples = samples;
        const Image f = Renderer(two).render(s, mats, o);
        const Image8 q = Renderer(two).render8(s, mats, o);
        ASSERT_EQ(q.rgba.size(), f.rgba.size());
        size_t mismatches = 0;
        for (size_t i = 0; i < f.rgba.size(); ++i) mismatches += q.rgba[i] != quantize8(f.rgba[i]);
        EXPECT_EQ(mismatches, 0u) << samples << " samples";
    }

    // Buffers reserved ahead (Renderer::reserve(), as `toonkit render` reserves them) are not
    // cleared: after a frame of another view left them full, the same image as a fresh
    // renderer's, for the reserved size, a smaller one, 8-bit and float.
    o.samples = 1;
    RenderOptions other = o;
    other.width = 260;
    other.height = 190;
    auto plain = mats;
    for (auto& m : plain) m.enableOutline = false;
    for (const bool eightBit : {true, false})
        for (const int width : {200, 120}) {
            RenderOptions want = o;
            want.width = width;
            Renderer reused(two);
            (void)reused.render8(s, plain, other);
            reused.reserve(s, mats, o, eightBit);
            if (eightBit)
                EXPECT_EQ(reused.render8(s, mats, want).rgba,
                          Renderer(two).render8(s, mats, want).rgba)
                    << width;
            else
                EXPECT_EQ(reused.render(s, mats, want).rgba,
                          Renderer(two).render(s, mats, want).rgba)
                    << width;
        }
}

// Closed meshes cast through their faces towards the light only (isClosedSurface): the
// image is the one an uncull shadow pass gives.
// Every toon pixel is the HBToon model of the triangle the rasterizer leaves there, with the
// vertex transforms and the perspective-correct interpolation written out one pixel at a time
// here: a sphere of pixel-sized triangles (pixels gathered across a batch, sixteen at a time
// where AVX-512 is) and a ground (long runs), to the bit.
TEST(Renderer, EveryToonPixelIsTheModelOfItsTriangle) {
    TempDir dir;
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 240, 140), makePlane(3)};
    d.nodes = {{"S", 0, "A", {1, 0.5f, 0.2f, 1}, {0, 1, 0}}, {"G", 1, "B", {0.3f, 0.6f, 0.3f, 1}}};
    d.camera = GltfDoc::CameraNode{{2, 2, 4}, {0, 0.8f, 0}, 0.8f, 0.1f, 30.0f};
    d.light = GltfDoc::LightNode{glm::normalize(glm::vec3(0.4f, 1, 0.3f))};
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    const Scene s = loadGltfScene(dir / "s.gltf", {}, diag);
    auto mats = bindMaterials(s, {}, diag);
    for (auto& m : mats) {
        m.enableSpecular = m.enableRim = true;
        m.specularIntensity = 3;
        m.ambientColor = glm::vec4(0.1f, 0.1f, 0.1f, 1);
    }
    RenderOptions o;
    o.width = 320;
    o.height = 240;
    o.shadows = false;
    o.outlines = false;
    ThreadPool pool(2);
    const Image img = Renderer(pool).render(s, mats, o);

    // The main pass's visibility: the same draws, drawn whole.
    const FrameSetup f = computeFrameSetup(s, o.width, o.height, o.shadowMapSize);
    std::vector<glm::mat4> clipFromObject;
    std::vector<DrawCall> draws;
    uint32_t idBase = 0;
    for (const MeshInstance& m : s.meshes) {
        clipFromObject.push_back(f.clipFromWorld * m.worldFromObject);
        draws.push_back({m.objectPositions,
                         clipFromObject.back(),
                         {},
                         m.indices,
                         Cull::Back,
                         glm::determinant(glm::mat3(m.worldFromObject)) < 0,
                         idBase});
        idBase += static_cast<uint32_t>(m.triangleCount());
    }
    DepthTarget visible;
    visible.reset(o.width, o.height, true);
    Rasterizer(pool).draw(draws, visible);

    size_t checked[2] = {}, wrong = 0;
    for (int y = 0; y < o.height; ++y)
        for (int x = 0; x < o.width; ++x) {
            const uint32_t id = visible.id[static_cast<size_t>(y) * o.width + x];
            if (id == 0) continue;
            const size_t mesh = id - 1 < draws[1].idBase ? 0 : 1;
            const MeshInstance& m = s.meshes[mesh];
            const uint32_t* tri = &m.indices[(id - 1 - draws[mesh].idBase) * 3];
            const glm::mat3 N = glm::inverseTranspose(glm::mat3(m.worldFromObject));
            glm::vec4 clip[3];
            glm::vec3 world[3], normal[3];
            for (int k = 0; k < 3; ++k) {
                const glm::vec4 p(m.objectPositions[tri[k]], 1);
                clip[k] = clipFromObject[mesh] * p;
                world[k] = glm::vec3(m.worldFromObject * p);
                const glm::vec3 n = N * m.objectNormals[tri[k]];
                const float len = std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z);
                normal[k] = {n.x / len, n.y / len, n.z / len};
            }
            const glm::vec2 ndc(2.0f * (x + 0.5f) / o.width - 1.0f,
                                1.0f - 2.0f * (y + 0.5f) / o.height);
            const glm::vec3 b = perspectiveBarycentrics(clip[0], clip[1], clip[2], ndc);
            ShadeInput in;
            for (int a = 0; a < 3; ++a) {
                in.worldPosition[a] = b[0] * world[0][a] + b[1] * world[1][a] + b[2] * world[2][a];
                in.worldNormal[a] = b[0] * normal[0][a] + b[1] * normal[1][a] + b[2] * normal[2][a];
            }
            in.cameraPosition = f.shadingEye;
            in.towardsLight = s.light.towardsLight;
            in.lightColor = s.light.radiance();
            const glm::vec4 want =
                glm::clamp(shadeHBToon(mats[m.materialSlot], in), glm::vec4(0.0f), glm::vec4(1.0f));
            const float* got = img.at(x, y);
            wrong += std::memcmp(got, &want[0], 4 * sizeof(float)) != 0;
            ++checked[mesh];
        }
    EXPECT_EQ(wrong, 0u);
    EXPECT_GT(checked[0], 10000u);  // the sphere, ~1 px a triangle
    EXPECT_GT(checked[1], 20000u);  // the ground
}

TEST(Renderer, ClosedMeshShadowCullingChangesNothing) {
    Scene s;
    MeshData sphere = makeUvSphere(1, 40, 24);
    s.meshes = {meshInstance(sphere, "ball", glm::translate(glm::mat4(1), glm::vec3(0, 1.1f, 0))),
                meshInstance(makePlane(6), "ground", glm::mat4(1))};
    viewBallOverGround(s, {0.5f, 0.8f, 0.2f});
    EXPECT_TRUE(isClosedSurface(s.meshes[0].objectPositions, s.meshes[0].indices));
    EXPECT_FALSE(isClosedSurface(s.meshes[1].objectPositions, s.meshes[1].indices));
    const Material m = shadowTestMaterial();
    const RenderOptions o = shadowTestOptions();
    ThreadPool pool(2);
    Renderer r(pool);
    s.meshes[0].closed = false;
    const Image twoSided = r.render(s, {m}, o);
    s.meshes[0].closed = true;
    RenderStats st;
    const Image culled = r.render(s, {m}, o, &st);
    EXPECT_LT(st.shadowPass.trianglesSetUp, sphere.indices.size() / 3 / 2 + 50);
    size_t differing = 0, shadowed = 0;
    for (size_t i = 0; i < culled.rgba.size(); i += 4) {
        differing += culled.rgba[i] != twoSided.rgba[i];
        shadowed += culled.rgba[i] > 0.05f && culled.rgba[i] < 0.15f;
    }
    EXPECT_EQ(differing, 0u);
    EXPECT_GT(shadowed, 500u);  // the ball's shadow on the ground and its own dark side
}

// The shadow pass draws shadowIndices where a mesh has them, which may read other vertices
// than its indices do (a seamed sphere's welded seam). Here they read a copy of every vertex
// that the indices never read: the shadow pass must take the vertices each run reads from
// shadowRunVertices, or it would project none of those it draws. The same pixels as drawing
// with every vertex projected, after a frame under another light.
TEST(Renderer, ShadowRunsProjectTheVerticesTheirOwnIndicesRead) {
    TempDir dir;
    GltfDoc doc;
    doc.meshes = {makeUvSphere(1, 96, 48), makePlane(6)};
    doc.nodes = {{"S", 0, "A", {1, 0.5f, 0.2f, 1}, {0, 1, 0}},
                 {"G", 1, "B", {0.3f, 0.6f, 0.3f, 1}}};
    doc.camera = GltfDoc::CameraNode{{2.5f, 2.5f, 3.0f}, {0, 0.6f, 0}, 0.9f, 0.1f, 30.0f};
    doc.light = GltfDoc::LightNode{glm::normalize(glm::vec3(0.3f, 1, 0.4f))};
    writeGltf(dir / "s.gltf", doc, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = loadGltfScene(dir / "s.gltf", {}, diag);
    const auto mats = bindMaterials(s, {}, diag);
    MeshInstance& m = s.meshes[0];
    const uint32_t n = static_cast<uint32_t>(m.objectPositions.size());
    m.objectPositions.insert(m.objectPositions.end(), m.objectPositions.begin(),
                             m.objectPositions.end());
    m.objectNormals.insert(m.objectNormals.end(), m.objectNormals.begin(), m.objectNormals.end());
    m.shadowIndices = m.indices;
    for (uint32_t& v : m.shadowIndices) v += n;
    m.runVertices = runVertexStretches(m.indices);
    m.shadowRunVertices = runVertexStretches(m.shadowIndices);
    RenderOptions o;
    o.width = 160;
    o.height = 120;
    o.shadowMapSize = 512;
    ThreadPool pool(2);
    Scene allProjected = s;
    for (MeshInstance& mesh : allProjected.meshes) {
        mesh.runVertices.clear();
        mesh.shadowRunVertices.clear();
    }
    const Image want = Renderer(pool).render(allProjected, mats, o);
    Renderer r(pool);
    Scene otherLight = s;
    otherLight.light.towardsLight = glm::normalize(glm::vec3(-0.5f, 1, -0.3f));
    (void)r.render(otherLight, mats, o);
    EXPECT_EQ(r.render(s, mats, o).rgba, want.rgba);
    // The sphere's shadow is on the ground: what the shadow pass draws shows.
    RenderOptions unshadowed = o;
    unshadowed.shadows = false;
    const Image without = Renderer(pool).render(s, mats, unshadowed);
    size_t changed = 0;
    for (size_t i = 0; i < want.rgba.size(); ++i) changed += want.rgba[i] != without.rgba[i];
    EXPECT_GT(changed, 300u);
}

namespace {

// A ball over a ground, as the headline: every mesh derived as a loaded one is.
Scene ballOverGround(float ballHeight, const glm::vec3& towardsLight, float tilt = 0.05f) {
    Scene s;
    s.meshes = {meshInstance(makeUvSphere(1, 48, 28), "ball",
                             glm::translate(glm::mat4(1), glm::vec3(0.3f, ballHeight, 0)), true),
                // Moved (and tilted), so that its plane is not simply y = 0 in either space.
                meshInstance(makePlane(6), "ground",
                             glm::rotate(glm::translate(glm::mat4(1), glm::vec3(0, -0.2f, 0)), tilt,
                                         glm::vec3(0, 0, 1)),
                             true)};
    viewBallOverGround(s, towardsLight);
    return s;
}

size_t shadowTrianglesDrawn(const Scene& s, const std::vector<Material>& mats,
                            const RenderOptions& o, ThreadPool& pool, Image* image = nullptr) {
    RenderStats st;
    Image out = Renderer(pool).render(s, mats, o, &st);
    if (image) *image = std::move(out);
    return st.shadowPass.trianglesIn;
}

}  // namespace

// A flat ground that everything else stands over casts nothing: the shadow pass leaves it out
// and the bands of the map no caster reaches unwritten, and the image is the same, pixel for
// pixel, as with the ground drawn into a map written whole.
TEST(Renderer, AGroundThatShadowsNothingIsLeftOutOfTheShadowPass) {
    ThreadPool pool(2);
    const Material m = shadowTestMaterial();
    const RenderOptions o = shadowTestOptions();
    // Resting on a level ground (its lowest vertex on the plane), and above a tilted one.
    for (const auto& [height, tilt] : {std::pair{0.8f, 0.0f}, std::pair{1.6f, 0.05f}}) {
        const Scene s = ballOverGround(height, {0.5f, 0.8f, 0.2f}, tilt);
        ASSERT_TRUE(s.meshes[1].objectPlane.has_value());
        ASSERT_FALSE(s.meshes[0].objectPlane.has_value());
        const size_t ball = s.meshes[0].triangleCount(), ground = s.meshes[1].triangleCount();
        Image left;
        EXPECT_EQ(shadowTrianglesDrawn(s, {m}, o, pool, &left), ball) << "height " << height;
        Scene drawn = s;
        drawn.meshes[1].objectPlane.reset();  // not known to be flat: drawn into the map
        Image whole;
        EXPECT_EQ(shadowTrianglesDrawn(drawn, {m}, o, pool, &whole), ball + ground);
        EXPECT_EQ(left.rgba, whole.rgba) << "height " << height;
        size_t shadowed = 0;
        for (size_t i = 0; i < left.rgba.size(); i += 4)
            shadowed += left.rgba[i] > 0.05f && left.rgba[i] < 0.15f;
        EXPECT_GT(shadowed, 500u);  // the ball's shadow on the ground and its own dark side
        // Without the ground most of the map is bands no caster reaches.
        const FrameSetup frame = computeFrameSetup(s, o.width, o.height, o.shadowMapSize);
        Rasterizer raster(pool);
        DepthTarget map;
        drawShadowMap(s, frame, o.shadowMapSize, raster, map);
        const auto clear = std::count(map.clearBands.begin(), map.clearBands.end(), 1);
        EXPECT_GT(clear, 0);
        EXPECT_LT(clear, static_cast<long>(map.clearBands.size()));
        drawShadowMap(drawn, frame, o.shadowMapSize, raster, map);
        EXPECT_LT(std::count(map.clearBands.begin(), map.clearBands.end(), 1), clear / 4);
    }
}

// A renderer's shadow map keeps its clear bands from frame to frame: a frame whose caster
// moved to other bands is what a new renderer draws.
TEST(Renderer, ShadowMapBandsKeptClearAcrossFramesChangeNothing) {
    ThreadPool pool(2);
    Material m;
    m.shadowThreshold = 0.2f;
    RenderOptions o;
    o.width = 200;
    o.height = 150;
    o.shadowMapSize = 512;
    const Scene first = ballOverGround(1.6f, {0.5f, 0.8f, 0.2f}, 0);
    Scene moved = first;
    moved.meshes[0].worldFromObject =
        glm::translate(glm::mat4(1), glm::vec3(-1.2f, 1.2f, 1.5f));  // other rows of the map
    Renderer kept(pool);
    const Image a = kept.render(first, {m}, o);
    const Image b = kept.render(moved, {m}, o);
    EXPECT_EQ(b.rgba, Renderer(pool).render(moved, {m}, o).rgba);
    EXPECT_EQ(kept.render(first, {m}, o).rgba, a.rgba);
    EXPECT_NE(a.rgba, b.rgba);
}

// What a flat mesh may shadow keeps it in the shadow pass: a ball sunk through it, and a light
// from below it (the ball is then on its dark side).
TEST(Renderer, AGroundThatMayShadowSomethingStaysInTheShadowPass) {
    ThreadPool pool(2);
    RenderOptions o;
    o.width = 120;
    o.height = 90;
    o.shadowMapSize = 256;
    const Scene sunk = ballOverGround(0.5f, {0.5f, 0.8f, 0.2f});
    const size_t all = sunk.meshes[0].triangleCount() + sunk.meshes[1].triangleCount();
    EXPECT_EQ(shadowTrianglesDrawn(sunk, {Material{}}, o, pool), all);
    const Scene under = ballOverGround(1.6f, {0.5f, -0.8f, 0.2f});
    EXPECT_EQ(shadowTrianglesDrawn(under, {Material{}}, o, pool), all);
    Scene grazing = ballOverGround(1.6f, {1, 0, 0});
    grazing.meshes[1].worldFromObject = glm::mat4(1);  // the light exactly along the plane
    EXPECT_EQ(shadowTrianglesDrawn(grazing, {Material{}}, o, pool), all);
}

// A target that keeps its clear bands: the first draw clears every band, and a later one
// leaves alone the bands still clear (no triangle reaches them then either), clears a band a
// triangle left, and draws the rest; each draw holds what a target drawn whole holds.
TEST(Raster, ClearBandsAreNotRewritten) {
    const int W = 64, H = 4 * Rasterizer::kBandHeight;
    auto triangleAt = [&](float y) {
        return std::vector<glm::vec4>{clipAt(10, y, 0.3f, W, H), clipAt(50, y + 4, 0.3f, W, H),
                                      clipAt(20, y + 20, 0.5f, W, H)};
    };
    const std::vector<uint32_t> idx = {0, 1, 2};
    ThreadPool pool(2);
    Rasterizer r(pool);
    DepthTarget kept;
    kept.keepClearBands = true;
    kept.reset(W, H, false);
    std::fill(kept.depth.begin(), kept.depth.end(), -7.0f);  // what a fresh buffer may hold
    auto drawBoth = [&](float y) {
        const std::vector<glm::vec4> clip = triangleAt(y);
        const DrawCall d{{}, glm::mat4(1.0f), clip, idx, Cull::None, false, 0};
        DepthTarget whole;
        whole.reset(W, H, false);
        r.draw(std::span<const DrawCall>(&d, 1), whole);
        kept.reset(W, H, false);
        r.draw(std::span<const DrawCall>(&d, 1), kept);
        EXPECT_TRUE(whole.clearBands.empty());
        return whole;
    };
    EXPECT_EQ(drawBoth(40).depth, kept.depth);  // every band cleared, band 1 drawn
    EXPECT_EQ(kept.clearBands, (std::vector<uint8_t>{1, 0, 1, 1}));
    const size_t inBand3 = static_cast<size_t>(3 * Rasterizer::kBandHeight + 5) * W + 7;
    kept.depth[inBand3] = -7.0f;  // a mark in a clear band: the next draw must not touch it
    DepthTarget whole = drawBoth(40);
    EXPECT_EQ(kept.depth[inBand3], -7.0f);
    kept.depth[inBand3] = 1.0f;
    EXPECT_EQ(whole.depth, kept.depth);
    // The triangle moves to band 2: band 1 is cleared again, band 2 drawn.
    EXPECT_EQ(drawBoth(72).depth, kept.depth);
    EXPECT_EQ(kept.clearBands, (std::vector<uint8_t>{1, 1, 0, 1}));
    // Another size: nothing is known to be clear.
    kept.reset(W, H / 2, false);
    EXPECT_TRUE(kept.clearBands.empty());
    // Ids are always written whole: no band is ever left.
    DepthTarget ids;
    ids.keepClearBands = true;
    ids.reset(W, H, true);
    const std::vector<glm::vec4> clip = triangleAt(40);
    const DrawCall d{{}, glm::mat4(1.0f), clip, idx, Cull::None, false, 0};
    r.draw(std::span<const DrawCall>(&d, 1), ids);
    EXPECT_TRUE(ids.clearBands.empty());
}

// After a draw into a target that keeps its clear bands, reachedLo and reachedHi give, per
// kReachRows rows, the first and last columns where a depth is below 1, as a scan of the
// depths finds them; holdsOne() follows from them, and is false for a target without them.
TEST(Raster, ReachedColumnsAreWhereADepthIsBelowOne) {
    const int W = 100, H = 4 * Rasterizer::kBandHeight;  // a width that is no multiple of 8
    ThreadPool pool(2);
    Rasterizer r(pool);
    DepthTarget map;
    map.keepClearBands = true;
    const std::vector<uint32_t> idx = {0, 1, 2, 3, 4, 5};
    auto check = [&](const std::vector<glm::vec4>& clip) {
        const DrawCall d{{}, glm::mat4(1.0f), clip, idx, Cull::None, false, 0};
        map.reset(W, H, false);
        r.draw(std::span<const DrawCall>(&d, 1), map);
        const int groups = H / DepthTarget::kReachRows;
        EXPECT_EQ(map.reachedLo.size(), static_cast<size_t>(groups));
        EXPECT_EQ(map.reachedHi.size(), static_cast<size_t>(groups));
        if (map.reachedLo.size() != static_cast<size_t>(groups) ||
            map.reachedHi.size() != static_cast<size_t>(groups))
            return -1;
        int reachedGroups = 0;
        for (int g = 0; g < groups; ++g) {
            int lo = W, hi = -1;
            for (int y = g * DepthTarget::kReachRows; y < (g + 1) * DepthTarget::kReachRows; ++y)
                for (int x = 0; x < W; ++x)
                    if (map.depth[static_cast<size_t>(y) * W + x] < 1.0f) {
                        lo = std::min(lo, x);
                        hi = std::max(hi, x);
                    }
            if (hi < 0) {
                EXPECT_GT(map.reachedLo[g], map.reachedHi[g]) << "rows group " << g;
                EXPECT_TRUE(map.holdsOne(0, W - 1, g * DepthTarget::kReachRows,
                                         (g + 1) * DepthTarget::kReachRows - 1));
                continue;
            }
            ++reachedGroups;
            EXPECT_EQ(map.reachedLo[g], lo) << "rows group " << g;
            EXPECT_EQ(map.reachedHi[g], hi) << "rows group " << g;
            const int y = g * DepthTarget::kReachRows;
            EXPECT_FALSE(map.holdsOne(lo, lo, y, y));
            EXPECT_FALSE(map.holdsOne(0, W - 1, y - 40, y + 3));
            if (lo > 0) EXPECT_TRUE(map.holdsOne(0, lo - 1, y, y + 1));
            if (hi < W - 1) EXPECT_TRUE(map.holdsOne(hi + 1, W - 1, y, y + 1));
        }
        return reachedGroups;
    };
    // Two triangles: one from the left edge to x = 38, one up to the right edge, over rows
    // 20 to 75; then moved to rows 70 to 120, so that rows drawn before are clear again.
    auto two = [&](float y0, float y1) {
        return std::vector<glm::vec4>{
            clipAt(0.2f, y0, 0.3f, W, H),  clipAt(38, y0 + 9, 0.4f, W, H),
            clipAt(5, y1, 0.5f, W, H),     clipAt(60, y0 + 30, 0.3f, W, H),
            clipAt(99.8f, y0, 0.6f, W, H), clipAt(99.5f, y1, 0.2f, W, H)};
    };
    EXPECT_EQ(check(two(20, 75)), 4);
    EXPECT_EQ(check(two(70, 120)), 4);
    EXPECT_EQ(check(two(70, 120)), 4);  // with the bands clear from the last draw left alone
    // Without clear bands kept, nothing is known.
    DepthTarget whole;
    whole.reset(W, H, false);
    const std::vector<glm::vec4> clip = two(20, 75);
    const DrawCall d{{}, glm::mat4(1.0f), clip, idx, Cull::None, false, 0};
    r.draw(std::span<const DrawCall>(&d, 1), whole);
    EXPECT_TRUE(whole.reachedLo.empty());
    EXPECT_FALSE(whole.holdsOne(0, 0, 0, 0));
}

// Pixels whose batch faces the light and looks only where no caster reached are lit without a
// lookup (most of a ground, once the ground is left out of the map), and the image is the one
// lookups give: the same as with the ground drawn into the map, where none is proven lit.
TEST(Renderer, PixelsAwayFromEveryCasterAreProvenLitWithoutALookup) {
    ThreadPool pool(2);
    const Material m = shadowTestMaterial();
    const RenderOptions o = shadowTestOptions();
    const Scene s = ballOverGround(0.8f, {0.5f, 0.8f, 0.2f}, 0);
    RenderStats st;
    const Image proven = Renderer(pool).render(s, {m}, o, &st);
    EXPECT_GT(st.provenLitPixels, st.shadedPixels / 10);  // the ball covers most of the frame
    EXPECT_LT(st.provenLitPixels, st.shadedPixels);
    Scene drawn = s;
    drawn.meshes[1].objectPlane.reset();  // drawn into the map, whose texels it then all reaches
    RenderStats looked;
    const Image lookedUp = Renderer(pool).render(drawn, {m}, o, &looked);
    EXPECT_LT(looked.provenLitPixels, st.provenLitPixels / 10);
    EXPECT_EQ(proven.rgba, lookedUp.rgba);
    // A material that receives no shadows is not looked up at all, nor counted.
    Material unshadowed = m;
    unshadowed.receiveShadows = false;
    RenderStats none;
    (void)Renderer(pool).render(s, {unshadowed}, o, &none);
    EXPECT_EQ(none.provenLitPixels, 0u);
}

// An untextured material lights every pixel of li = 1 and shadow 1 in one colour per state of
// its specular and rim (each exactly 0 or exactly full): long runs proven so are filled with it
// unshaded. The image and the labels are those of shading every pixel (uniformRuns off), for
// a ground without specular or rim, one with the in-memory headline's (a rim over much of it),
// and one whose highlight lies on it; with N·L of the ground just above and just below T + S,
// light from two sides, a ball resting on a level ground and one over a tilted ground, and
// four samples a pixel (the float frame).
TEST(Renderer, UniformlyLitRunsAreTheShadedColourAndBand) {
    ThreadPool pool(2);
    // The third light mirrors the camera in the ground: the highlight lies on it.
    for (const glm::vec3& towards :
         {glm::vec3(0.5f, 0.8f, 0.2f), glm::vec3(-0.7f, 0.5f, 0.4f), glm::vec3(-3, 2.5f, -4)})
        for (const auto& [height, tilt] : {std::pair{0.8f, 0.0f}, std::pair{1.6f, 0.05f}}) {
            const Scene s = ballOverGround(height, towards, tilt);
            // The ground's N·L, as every one of its pixels has it within rounding.
            const glm::vec3 up =
                glm::normalize(glm::mat3(s.meshes[1].worldFromObject) * glm::vec3(0, 1, 0));
            const float nl = glm::dot(up, glm::normalize(towards));
            for (const int terms : {0, 1, 2})
                for (const float margin : {1e-4f, -1e-4f, 0.3f})
                    for (const int samples : {1, 4}) {
                        Material m = shadowTestMaterial();
                        m.shadowSmoothness = 0.01f;
                        m.shadowThreshold = nl - m.shadowSmoothness - margin;
                        if (terms >= 1) {  // the in-memory headline's rim and specular
                            m.enableRim = m.enableSpecular = true;
                            m.specularIntensity = 18;
                        }
                        if (terms == 2) {  // a wide highlight with a sharp edge, a narrow rim
                            m.specularIntensity = 3;
                            m.specularSmoothness = 0.005f;
                            m.rimAmount = 0.1f;
                        }
                        RenderOptions o = shadowTestOptions();
                        o.samples = samples;
                        std::vector<uint32_t> labels, shadedLabels;
                        o.labels = &labels;
                        RenderStats st, full;
                        const Image uniform = Renderer(pool).render(s, {m}, o, &st);
                        o.labels = &shadedLabels;
                        o.uniformRuns = false;
                        const Image each = Renderer(pool).render(s, {m}, o, &full);
                        const std::string what =
                            "light " + std::to_string(towards.x) + " tilt " + std::to_string(tilt) +
                            " terms " + std::to_string(terms) + " margin " +
                            std::to_string(margin) + " samples " + std::to_string(samples);
                        EXPECT_EQ(uniform.rgba, each.rgba) << what;
                        EXPECT_EQ(labels, shadedLabels) << what;
                        EXPECT_EQ(full.uniformPixels, 0u) << what;
                        if (margin > 0)
                            EXPECT_GT(st.uniformPixels, st.shadedPixels / 20) << what;
                        else
                            EXPECT_EQ(st.uniformPixels, 0u) << what;  // li < 1 on the ground
                    }
        }
}

// A frame's world bounds are Scene::worldBounds(), every vertex transformed (one no triangle
// reads included), whether a mesh is only scaled and moved (its vertex box's corners) or
// turned too (every vertex), on the pool's threads or not.
TEST(Frame, WorldBoundsFromTheVertexBoxAreEveryVertexs) {
    ThreadPool pool(2);
    MeshData sphere = makeUvSphere(1.3f, 60, 40);
    sphere.positions.push_back({0.2f, 2.5f, -0.4f});  // read by no triangle, over the top
    sphere.normals.push_back({0, 1, 0});
    const glm::mat4 moved = glm::scale(glm::translate(glm::mat4(1), glm::vec3(0.7f, -3.1f, 2.2f)),
                                       glm::vec3(0.9f, 1.7f, 0.3f));
    for (const glm::mat4& W : {moved, glm::rotate(moved, 0.4f, glm::vec3(0.2f, 1, 0.1f)),
                               glm::scale(moved, glm::vec3(-1, 1, 1))}) {
        Scene s;
        s.meshes = {meshInstance(sphere, "ball", W, true),
                    meshInstance(makePlane(5), "ground", glm::mat4(1), true)};
        s.materialSlots = {{"m", glm::vec4(1)}};
        ASSERT_FALSE(s.meshes[0].objectVertexBounds.empty());
        EXPECT_EQ(s.meshes[0].objectVertexBounds.hi.y, 2.5f);
        const Bounds want = s.worldBounds(), got = parallelWorldBounds(s, pool);
        EXPECT_EQ(got.lo, want.lo);
        EXPECT_EQ(got.hi, want.hi);
        s.meshes[0].objectVertexBounds = Bounds{};  // unknown: every vertex is read
        const Bounds scanned = parallelWorldBounds(s, pool);
        EXPECT_EQ(scanned.lo, want.lo);
        EXPECT_EQ(scanned.hi, want.hi);
    }
}

TEST(Renderer, RefusesSillySizes) {
    RenderOptions o;
    o.width = 0;
    EXPECT_THROW(validateRenderOptions(o), Error);
    o.width = 100000;
    EXPECT_THROW(validateRenderOptions(o), Error);
    o.width = 100;
    o.samples = 3;
    EXPECT_THROW(validateRenderOptions(o), Error);
    o.samples = 16;
    o.width = o.height = 16000;
    EXPECT_THROW(validateRenderOptions(o), Error);
}

TEST(Renderer, MatThenJsonRendersTheSameImageAsTheMat) {
    TempDir dir;
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 32, 20), makePlane(3)};
    d.nodes = {{"S", 0, "Ball", {1, 1, 1, 1}, {0, 1, 0}},
               {"G", 1, "Ground", {0.5f, 0.5f, 0.5f, 1}}};
    d.camera = GltfDoc::CameraNode{{2, 2, 4}, {0, 0.8f, 0}, 0.8f, 0.1f, 30.0f};
    d.light = GltfDoc::LightNode{glm::normalize(glm::vec3(0.4f, 1, 0.3f))};
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = loadGltfScene(dir / "s.gltf", {}, diag);
    const std::string mat = testData("materials/toon_full.mat");
    auto fromMat = bindMaterials(s, parseMaterialBindings({mat}), diag);
    std::ostringstream json;
    writeJsonMaterial(json, loadMaterialFile(mat, diag).front());
    std::ofstream(dir / "toon_full.json") << json.str();
    auto fromJson = bindMaterials(s, parseMaterialBindings({dir / "toon_full.json"}), diag);
    RenderOptions o;
    o.width = 160;
    o.height = 120;
    o.shadowMapSize = 512;
    ThreadPool pool(2);
    Renderer r(pool);
    EXPECT_EQ(r.render(s, fromMat, o).rgba, r.render(s, fromJson, o).rgba);
}

TEST(Topology, SupportingPlaneOfFlatMeshesOnly) {
    auto planeOf = [](const MeshData& d) {
        Bounds b;
        for (const glm::vec3& p : d.positions) b.extend(p);
        return supportingPlane(d.positions, d.indices, b);
    };
    // A grid tilted and moved: its plane, whichever way round.
    const glm::mat4 place = glm::rotate(glm::translate(glm::mat4(1), glm::vec3(1, 2, 3)), 0.7f,
                                        glm::normalize(glm::vec3(1, 0.2f, -0.4f)));
    MeshData grid;
    for (int j = 0; j <= 8; ++j)
        for (int i = 0; i <= 8; ++i)
            grid.positions.push_back(glm::vec3(place * glm::vec4(i - 4.0f, 0, j - 4.0f, 1)));
    for (uint32_t j = 0; j < 8; ++j)
        for (uint32_t i = 0; i < 8; ++i) {
            const uint32_t a = j * 9 + i;
            grid.indices.insert(grid.indices.end(), {a, a + 9, a + 10, a, a + 10, a + 1});
        }
    const auto plane = planeOf(grid);
    ASSERT_TRUE(plane.has_value());
    const glm::dvec3 want = glm::normalize(glm::dvec3(glm::mat3(place) * glm::vec3(0, 1, 0)));
    EXPECT_NEAR(std::abs(glm::dot(glm::dvec3(*plane), want)), 1.0, 1e-6);
    for (const glm::vec3& p : grid.positions)
        EXPECT_NEAR(glm::dot(glm::dvec3(*plane), glm::dvec3(p)) + plane->w, 0.0, 1e-5);
    // Not flat: a sphere, and the grid with one vertex lifted by 1e-4 of its extent.
    EXPECT_FALSE(planeOf(makeUvSphere(1, 24, 12)).has_value());
    MeshData lifted = grid;
    lifted.positions[40] += glm::vec3(glm::mat3(place) * glm::vec3(0, 8e-4f, 0));
    EXPECT_FALSE(planeOf(lifted).has_value());
    // No triangle of non-zero area, or a vertex that is not finite: no plane.
    MeshData line = grid;
    for (auto& p : line.positions) p = glm::vec3(p.x, 0, 0);
    EXPECT_FALSE(planeOf(line).has_value());
    MeshData nan = grid;
    nan.positions[7].y = std::numeric_limits<float>::quiet_NaN();
    EXPECT_FALSE(planeOf(nan).has_value());
    MeshData inf = grid;
    inf.positions[7].y = std::numeric_limits<float>::infinity();
    EXPECT_FALSE(planeOf(inf).has_value());
}

TEST(Topology, ClosedSurfaces) {
    // A box with a vertex per face corner: closed through shared positions.
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    EXPECT_TRUE(isClosedSurface(box.positions, box.indices));
    // One face fewer, or one face wound the other way: not closed.
    std::vector<uint32_t> open(box.indices.begin(), box.indices.end() - 6);
    EXPECT_FALSE(isClosedSurface(box.positions, open));
    std::vector<uint32_t> flipped = box.indices;
    std::swap(flipped[1], flipped[2]);
    std::swap(flipped[4], flipped[5]);
    EXPECT_FALSE(isClosedSurface(box.positions, flipped));
    // Every face flipped is closed again (inside out): still safe to cull for shadows.
    for (size_t t = 6; t < flipped.size(); t += 3) std::swap(flipped[t + 1], flipped[t + 2]);
    EXPECT_NE(flipped, box.indices);
    EXPECT_TRUE(isClosedSurface(box.positions, flipped));
    EXPECT_FALSE(isClosedSurface(makePlane(2).positions, makePlane(2).indices));
    MeshData sphere = makeUvSphere(1, 30, 17);
    EXPECT_TRUE(isClosedSurface(sphere.positions, sphere.indices));
}
