// Issue 16: the albedo texture — sampler, uv mapping, loaders (glTF, Unity .mat, JSON),
// binding, and the CPU renderer against a reference computed here from the model.

#include "toonkit/model/texture.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <filesystem>
#include <glm/gtc/constants.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <random>
#include <sstream>
#include <tuple>

#include "gltf_doc.h"
#include "test_paths.h"
#include "toonkit/image/image.h"
#include "toonkit/material/io.h"
#include "toonkit/raster/renderer.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/scene.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/threadpool.h"

using namespace toonkit;

namespace {

Texture rowTexture(std::vector<float> reds) {
    Texture t;
    t.width = static_cast<int>(reds.size());
    t.height = 1;
    for (float r : reds) t.rgb.insert(t.rgb.end(), {r, 0.5f, 1 - r});
    return t;
}

float redAt(const Texture& t, TextureWrap w, float u) {
    return sampleTexture(t, w, TextureWrap::ClampToEdge, {u, 0.5f}).r;
}

// Every texel differs (red with x, green with y, blue a checker).
Image8 checker(int w, int h) {
    Image8 im(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            uint8_t* p = im.at(x, y);
            p[0] = static_cast<uint8_t>(20 + x * 30);
            p[1] = static_cast<uint8_t>(240 - y * 30);
            p[2] = (x + y) % 2 ? 220 : 30;
            p[3] = 255;
        }
    return im;
}

GltfDoc quadDoc(const GltfTexture& tex, glm::vec2 uv0 = {0, 1}, glm::vec2 uv1 = {1, 0}) {
    GltfDoc doc;
    doc.meshes.push_back(makeQuad(1, uv0, uv1));
    GltfNode n;
    n.name = "Quad";
    n.mesh = 0;
    n.material = "Tex";
    n.baseColor = glm::vec4(0.5f, 0.5f, 0.5f, 1);
    n.baseColorTexture = tex;
    doc.nodes.push_back(n);
    doc.camera = GltfDoc::CameraNode{{0, 0, 3}, {0, 0, 0}, 0.9f, 0.1f, std::nullopt};
    doc.light = GltfDoc::LightNode{{0, 0, 1}, glm::vec3(1), 1};
    return doc;
}

Scene load(const std::string& path, Diagnostics& diag) {
    return loadGltfScene(path, SceneLoadOptions{}, diag);
}

}  // namespace

TEST(TextureSampler, BilinearBetweenTexelCentresWithEachWrap) {
    const Texture t = rowTexture({0.0f, 1.0f});
    // Texel centres are exact; halfway between them is the mean.
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::Repeat, 0.25f), 0.0f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::Repeat, 0.75f), 1.0f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::Repeat, 0.5f), 0.5f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::Repeat, 0.375f), 0.25f);
    // At u = 0 repeat mixes the last texel in, clamp and mirror do not.
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::Repeat, 0.0f), 0.5f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::ClampToEdge, 0.0f), 0.0f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::MirroredRepeat, 0.0f), 0.0f);
    // One period on: repeat starts again, mirror runs backwards, clamp stays at the edge.
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::Repeat, 1.25f), 0.0f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::MirroredRepeat, 1.25f), 1.0f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::MirroredRepeat, 1.75f), 0.0f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::ClampToEdge, 1.75f), 1.0f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::Repeat, -0.75f), 0.0f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::MirroredRepeat, -0.25f), 0.0f);
    EXPECT_FLOAT_EQ(redAt(t, TextureWrap::MirroredRepeat, -0.75f), 1.0f);
    // Per axis: v clamps while u repeats.
    Texture col = rowTexture({0.0f, 1.0f, 0.5f});
    col.height = 3;
    col.width = 1;
    EXPECT_FLOAT_EQ(
        sampleTexture(col, TextureWrap::Repeat, TextureWrap::ClampToEdge, {7.3f, 0.9f}).r, 0.5f);
    EXPECT_FLOAT_EQ(sampleTexture(col, TextureWrap::Repeat, TextureWrap::Repeat, {0.2f, 1.0f}).r,
                    0.25f);
}

TEST(TextureSampler, WrapTexelFollowsOpenGL) {
    for (int i = -9; i <= 9; ++i) {
        const int n = 3;
        // OpenGL 4.6, 8.14.2: mirror(a) = a >= 0 ? a : -(1 + a); (n-1) - mirror((i mod 2n) - n).
        const int m = ((i % (2 * n)) + 2 * n) % (2 * n) - n;
        const int mirrored = (n - 1) - (m >= 0 ? m : -(1 + m));
        EXPECT_EQ(wrapTexel(i, n, TextureWrap::MirroredRepeat), mirrored) << i;
        EXPECT_EQ(wrapTexel(i, n, TextureWrap::Repeat), ((i % n) + n) % n) << i;
        EXPECT_EQ(wrapTexel(i, n, TextureWrap::ClampToEdge), std::clamp(i, 0, n - 1)) << i;
    }
}

TEST(TextureMapping, UnityScaleAndOffsetActInUnitysVUpConvention) {
    TextureRef ref;
    ref.scale = {2, 1.5f};
    ref.offset = {0.25f, 0.1f};
    const glm::vec2 uv = ref.textureFromMeshUv() * glm::vec3(0.3f, 0.2f, 1);
    // u: 0.3·2 + 0.25; v: 1 − ((1 − 0.2)·1.5 + 0.1).
    EXPECT_NEAR(uv.x, 0.85f, 1e-6f);
    EXPECT_NEAR(uv.y, -0.3f, 1e-6f);
}

TEST(TextureMapping, KhrTextureTransformFollowsTheIssuesFormula) {
    TempDir dir;
    writeImage(dir / "c.png", checker(4, 4));
    GltfTexture tex;
    tex.uri = "c.png";
    tex.transform = GltfTexture::Transform{{0.25f, -0.5f}, {2, 3}, 0.4f, std::nullopt};
    writeGltf(dir / "s.gltf", quadDoc(tex), GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    ASSERT_TRUE(s.materialSlots[0].baseColorTexture);
    const glm::mat3x2 m = s.materialSlots[0].baseColorTexture->textureFromMeshUv();
    const float c = std::cos(0.4f), sn = std::sin(0.4f), u = 0.3f, v = 0.7f;
    const glm::vec2 got = m * glm::vec3(u, v, 1);
    EXPECT_NEAR(got.x, c * 2 * u + sn * 3 * v + 0.25f, 1e-5f);
    EXPECT_NEAR(got.y, -sn * 2 * u + c * 3 * v - 0.5f, 1e-5f);
    EXPECT_FALSE(diag.contains("not used")) << "KHR_texture_transform is used";
}

// The renderer's batch sampler is sampleTexture(), bit for bit: every wrap pair, texture
// sizes with one texel across, coordinates inside, outside and far outside [0, 1].
TEST(TextureSampler, BatchIsTheScalarSamplerBitForBit) {
    std::mt19937 rng(16);
    std::uniform_real_distribution<float> near(-2.5f, 3.5f), texel(0, 1), far(-5e6f, 5e6f);
    const TextureWrap wraps[] = {TextureWrap::Repeat, TextureWrap::ClampToEdge,
                                 TextureWrap::MirroredRepeat};
    TempDir dir;
    for (auto [w, h, eightBit] : {std::tuple{1, 1, false},
                                  {1, 5, false},
                                  {7, 3, false},
                                  {16, 16, false},
                                  {64, 2, false},
                                  {1, 1, true},
                                  {5, 3, true},
                                  {32, 8, true},  // powers of two: Repeat by a mask
                                  {33, 17, true}}) {
        Texture t;
        if (eightBit) {  // a PNG, decoded as the renderer decodes it: its bytes are kept too
            Image8 im(w, h);
            for (auto& c : im.rgba) c = static_cast<uint8_t>(rng() % 256);
            writeImage(dir / "t.png", im);
            t = decodeTexture(dir / "t.png");
            ASSERT_EQ(t.rgbx8.size(), size_t(w) * h * 4);
        } else {
            t.width = w;
            t.height = h;
            for (int k = 0; k < w * h * 3; ++k) t.rgb.push_back(texel(rng));
        }
        std::vector<float> u(300), v(300);
        for (size_t i = 0; i < u.size(); ++i) {
            u[i] = i % 50 == 0 ? far(rng) : near(rng);
            v[i] = i % 70 == 0 ? far(rng) : (i % 3 == 0 ? 0.5f / h : near(rng));
        }
        for (TextureWrap ws : wraps)
            for (TextureWrap wt : wraps) {
                std::vector<float> r(u.size()), g(u.size()), b(u.size());
                sampleTextureBatch(t, ws, wt, static_cast<int>(u.size()), u.data(), v.data(),
                                   r.data(), g.data(), b.data());
                for (size_t i = 0; i < u.size(); ++i) {
                    const glm::vec3 want = sampleTexture(t, ws, wt, {u[i], v[i]});
                    ASSERT_EQ(std::bit_cast<uint32_t>(r[i]), std::bit_cast<uint32_t>(want.r))
                        << w << "x" << h << " at " << u[i] << ", " << v[i];
                    ASSERT_EQ(std::bit_cast<uint32_t>(g[i]), std::bit_cast<uint32_t>(want.g));
                    ASSERT_EQ(std::bit_cast<uint32_t>(b[i]), std::bit_cast<uint32_t>(want.b));
                }
            }
    }
}

TEST(GltfTextures, ImagesFromFileDataUriAndBufferViewWithWrapAndSecondUvSet) {
    TempDir dir;
    writeImage(dir / "c.png", checker(4, 4));
    const std::string bytes = readTextFile(dir / "c.png");
    GltfDoc doc;
    const char* names[] = {"File", "DataUri", "BufferView"};
    for (int k = 0; k < 3; ++k) {
        MeshData m = makeQuad(1, {0, 1}, {1, 0});
        m.texcoords.push_back({{0.5f, 0.5f}, {0.6f, 0.5f}, {0.6f, 0.4f}, {0.5f, 0.4f}});
        doc.meshes.push_back(m);
        GltfNode n;
        n.name = names[k];
        n.mesh = k;
        n.material = names[k];
        n.translation = {3.0f * k, 0, 0};
        GltfTexture t;
        t.storage = static_cast<GltfTexture::Storage>(k);
        t.uri = "c.png";
        t.bytes = bytes;
        t.texCoord = k == 2 ? 1 : 0;
        t.wrapS = k == 1 ? TextureWrap::ClampToEdge : TextureWrap::MirroredRepeat;
        t.wrapT = k == 1 ? TextureWrap::MirroredRepeat : TextureWrap::Repeat;
        n.baseColorTexture = t;
        n.alphaMode = k == 2 ? "MASK" : "";
        doc.nodes.push_back(n);
    }
    writeGltf(dir / "s.glb", doc, GltfContainer::Glb);
    Diagnostics diag;
    Scene s = load(dir / "s.glb", diag);
    ASSERT_EQ(s.images.size(), 3u);
    EXPECT_EQ(s.images[0].path, (dir.path / "c.png").lexically_normal().string());
    EXPECT_TRUE(s.images[0].bytes.empty());
    EXPECT_EQ(s.images[1].bytes, bytes);
    EXPECT_EQ(s.images[1].mimeType, "image/png");
    EXPECT_EQ(s.images[2].bytes, bytes);
    EXPECT_EQ(s.images[2].mimeType, "image/png");
    ASSERT_EQ(s.materialSlots.size(), 3u);
    const auto& t0 = *s.materialSlots[0].baseColorTexture;
    const auto& t1 = *s.materialSlots[1].baseColorTexture;
    const auto& t2 = *s.materialSlots[2].baseColorTexture;
    EXPECT_EQ(t0.wrapS, TextureWrap::MirroredRepeat);
    EXPECT_EQ(t0.wrapT, TextureWrap::Repeat);
    EXPECT_EQ(t1.wrapS, TextureWrap::ClampToEdge);
    EXPECT_EQ(t1.wrapT, TextureWrap::MirroredRepeat);
    EXPECT_EQ(t0.gltfImage, 0);
    EXPECT_FALSE(t0.path.empty());
    EXPECT_TRUE(t1.path.empty());
    EXPECT_EQ(t2.texCoord, 1);
    EXPECT_NE(t0.referencedBy.find("material 'File'"), std::string::npos);
    EXPECT_EQ(s.materialSlots[2].alphaMode, "MASK");
    EXPECT_TRUE(diag.contains("MASK")) << "MASK/BLEND get a warning";
    ASSERT_EQ(s.meshes[0].texcoords.size(), 2u);
    EXPECT_EQ(s.meshes[0].texcoords[0][2], glm::vec2(1, 0));
    EXPECT_EQ(s.meshes[0].texcoords[1][3], glm::vec2(0.5f, 0.4f));
}

// A data URI of a type tinygltf does not decode itself (it knows PNG, JPEG, BMP and GIF) is
// still an embedded image, not a file name. The payload here is a PNG under another label:
// the decoder goes by the bytes' signature, the exporters by the label.
TEST(GltfTextures, DataUriOfAnotherTypeIsAnEmbeddedImage) {
    TempDir dir;
    writeImage(dir / "c.png", checker(4, 4));
    GltfDoc doc;
    MeshData m = makeQuad(1, {0, 1}, {1, 0});
    doc.meshes.push_back(m);
    GltfNode n;
    n.name = "Quad";
    n.mesh = 0;
    n.material = "Quad";
    GltfTexture t;
    t.storage = GltfTexture::Storage::DataUri;
    t.bytes = readTextFile(dir / "c.png");
    t.mimeType = "image/webp";
    n.baseColorTexture = t;
    doc.nodes.push_back(n);
    writeGltf(dir / "s.gltf", doc, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    ASSERT_EQ(s.images.size(), 1u);
    EXPECT_TRUE(s.images[0].path.empty());
    EXPECT_EQ(s.images[0].mimeType, "image/webp");
    EXPECT_EQ(s.images[0].bytes, t.bytes);
    TextureCache cache;
    const Texture& tex = cache.get(*s.materialSlots[0].baseColorTexture, s);
    EXPECT_EQ(tex.width, 4);
    EXPECT_EQ(tex.height, 4);
}

TEST(GltfTextures, QuantizedTexcoordsAreNormalized) {
    TempDir dir;
    toonkit::testing::Doc d;
    MeshData q = makeQuad(1, {0, 1}, {1, 0});
    std::vector<uint8_t> u8 = {0, 255, 255, 255, 255, 0, 0, 0};
    std::vector<uint16_t> u16 = {0, 65535, 32768, 65535, 65535, 0, 0, 0};
    const int a0 = d.accessor(u8, 5121, "VEC2", 4, true);
    const int a1 = d.accessor(u16, 5123, "VEC2", 4, true);
    d.node({{"mesh", d.mesh({{"POSITION", d.vec3(q.positions)},
                             {"NORMAL", d.vec3(q.normals)},
                             {"TEXCOORD_0", a0},
                             {"TEXCOORD_1", a1}},
                            d.indices(q.indices))}});
    d.write(dir / "q.gltf");
    Diagnostics diag;
    Scene s = load(dir / "q.gltf", diag);
    ASSERT_EQ(s.meshes[0].texcoords.size(), 2u);
    EXPECT_EQ(s.meshes[0].texcoords[0][1], glm::vec2(1, 1));
    EXPECT_EQ(s.meshes[0].texcoords[0][2], glm::vec2(1, 0));
    EXPECT_FLOAT_EQ(s.meshes[0].texcoords[1][1].x, 32768.0f / 65535.0f);
}

TEST(GltfTextures, FlatNormalDeIndexingKeepsTexcoordsWithTheirVertices) {
    TempDir dir;
    writeImage(dir / "c.png", checker(4, 4));
    GltfTexture tex;
    tex.uri = "c.png";
    GltfDoc doc = quadDoc(tex, {0.1f, 0.9f}, {0.7f, 0.2f});
    doc.withNormals = false;
    writeGltf(dir / "s.gltf", doc, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    const auto& m = s.meshes[0];
    ASSERT_EQ(m.texcoords[0].size(), m.objectPositions.size());
    for (size_t i = 0; i < m.objectPositions.size(); ++i) {
        const glm::vec3 p = m.objectPositions[i];
        EXPECT_EQ(m.texcoords[0][i], glm::vec2(p.x < 0 ? 0.1f : 0.7f, p.y < 0 ? 0.9f : 0.2f));
    }
}

TEST(UnityMatTexture, GuidResolvesThroughTheProjectsMetaFiles) {
    Diagnostics diag;
    const std::string mat = testData("unity_project/Assets/Materials/x.mat");
    auto mats = loadMaterialFile(mat, diag);
    ASSERT_TRUE(mats[0].mainTex);
    const TextureRef& t = *mats[0].mainTex;
    EXPECT_EQ(std::filesystem::canonical(t.path),
              std::filesystem::canonical(testData("unity_project/Assets/Textures/checker.png")));
    EXPECT_EQ(t.scale, glm::vec2(2, 1.5f));  // _MainTex's, not _DetailAlbedoMap's
    EXPECT_EQ(t.offset, glm::vec2(0.25f, 0.1f));
    EXPECT_EQ(t.wrapS, TextureWrap::MirroredRepeat);  // wrapU: 2
    EXPECT_EQ(t.wrapT, TextureWrap::ClampToEdge);     // wrapV: 1
    EXPECT_NE(t.referencedBy.find("x.mat"), std::string::npos);
    EXPECT_EQ(diag.warningCount(), 0u);
}

TEST(UnityMatTexture, UnresolvableGuidWarnsNamingTheMatAndTheGuid) {
    Diagnostics diag;
    auto mats = loadMaterialFile(testData("unity_project/Assets/Materials/unresolved.mat"), diag);
    EXPECT_FALSE(mats[0].mainTex);
    EXPECT_TRUE(
        diag.contains("unresolved.mat: _MainTex names the texture guid "
                      "deadbeefdeadbeefdeadbeefdeadbeef"));
    // Outside any Unity project: the same kind of warning.
    Diagnostics outside;
    TempDir dir;
    std::filesystem::copy_file(testData("unity_project/Assets/Materials/x.mat"), dir / "y.mat");
    EXPECT_FALSE(loadMaterialFile(dir / "y.mat", outside)[0].mainTex);
    EXPECT_TRUE(outside.contains("y.mat: _MainTex names the texture guid 5c0ffee0"));
}

TEST(JsonTexture, NestedAndFlatFormsRelativePathsAndRoundTrip) {
    TempDir dir;
    std::filesystem::create_directories(dir.path / "sub");
    writeTextFileAtomically(dir / "sub/nested.json", R"({"shader": "HBToon", "properties": {
        "_MainTex": {"path": "../tex/a.png", "scale": [2, 3], "offset": [0.5, 0.25],
                     "wrap": ["mirror", "clamp"]}}})");
    writeTextFileAtomically(
        dir / "flat.json",
        R"({"shader": "HBToon", "_MainTex": {"path": "b.png", "wrap": "clamp"}})");
    Diagnostics diag;
    Material n = loadMaterialFile(dir / "sub/nested.json", diag)[0];
    ASSERT_TRUE(n.mainTex);
    EXPECT_EQ(n.mainTex->path, (dir.path / "tex/a.png").string());
    EXPECT_EQ(n.mainTex->scale, glm::vec2(2, 3));
    EXPECT_EQ(n.mainTex->offset, glm::vec2(0.5f, 0.25f));
    EXPECT_EQ(n.mainTex->wrapS, TextureWrap::MirroredRepeat);
    EXPECT_EQ(n.mainTex->wrapT, TextureWrap::ClampToEdge);
    Material f = loadMaterialFile(dir / "flat.json", diag)[0];
    ASSERT_TRUE(f.mainTex);
    EXPECT_EQ(f.mainTex->path, (dir.path / "b.png").string());
    EXPECT_EQ(f.mainTex->wrapS, TextureWrap::ClampToEdge);
    EXPECT_EQ(f.mainTex->wrapT, TextureWrap::ClampToEdge);
    for (JsonLayout layout : {JsonLayout::Nested, JsonLayout::Flat}) {
        std::ostringstream out;
        writeJsonMaterial(out, n, layout);
        Material back = parseJsonMaterials(out.str(), dir / "elsewhere/x.json", diag)[0];
        ASSERT_TRUE(back.mainTex);
        EXPECT_EQ(back.mainTex->path, n.mainTex->path);  // absolute stays absolute
        back.mainTex->referencedBy = n.mainTex->referencedBy;
        back.name = n.name;
        EXPECT_EQ(back, n);
    }
    // A bad wrap names the file.
    writeTextFileAtomically(
        dir / "bad.json", R"({"shader": "HBToon", "_MainTex": {"path": "b.png", "wrap": "tile"}})");
    try {
        loadMaterialFile(dir / "bad.json", diag);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("bad.json: _MainTex wrap"), std::string::npos);
    }
}

TEST(TextureBinding, GltfTextureUnlessTheBoundMaterialHasItsOwn) {
    TempDir dir;
    writeImage(dir / "c.png", checker(4, 4));
    GltfTexture tex;
    tex.uri = "c.png";
    writeGltf(dir / "s.gltf", quadDoc(tex), GltfContainer::Embedded);
    writeTextFileAtomically(dir / "plain.json",
                            R"({"shader": "HBToon", "properties": {"_Color": [1, 0, 1, 1]}})");
    writeTextFileAtomically(dir / "own.json",
                            R"({"shader": "HBToon", "_MainTex": {"path": "other.png"}})");
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    auto own = bindMaterials(s, {}, diag);
    ASSERT_TRUE(own[0].mainTex);
    EXPECT_EQ(own[0].color, glm::vec4(0.5f, 0.5f, 0.5f, 1));  // baseColorFactor
    auto plain = bindMaterials(s, parseMaterialBindings({dir / "plain.json"}), diag);
    ASSERT_TRUE(plain[0].mainTex);
    EXPECT_EQ(plain[0].mainTex->gltfImage, 0);
    EXPECT_EQ(plain[0].color, glm::vec4(1, 0, 1, 1));  // not × baseColorFactor
    auto other = bindMaterials(s, parseMaterialBindings({dir / "own.json"}), diag);
    ASSERT_TRUE(other[0].mainTex);
    EXPECT_EQ(other[0].mainTex->path, dir / "other.png");
    // Rendering it: the missing file is named with who referenced it.
    ThreadPool pool(1);
    Renderer r(pool);
    RenderOptions o;
    o.width = 16;
    o.height = 16;
    try {
        r.render(s, other, o);
        FAIL();
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("other.png"), std::string::npos) << m;
        EXPECT_NE(m.find("own.json: _MainTex"), std::string::npos) << m;
    }
}

// The reference: a quad facing the camera (so screen-linear uv) under a light along its
// normal, diffuse only: pixel = _Color × texel(uv) × light, with the texture's bilinear
// lookup written here from the issue's definition, on the bytes of the PNG.
TEST(TextureRender, FlatLitQuadMatchesTheModelComputedDirectly) {
    TempDir dir;
    const Image8 img = checker(5, 4);
    writeImage(dir / "c.png", img);
    for (TextureWrap wrap :
         {TextureWrap::Repeat, TextureWrap::ClampToEdge, TextureWrap::MirroredRepeat}) {
        GltfTexture tex;
        tex.uri = "c.png";
        tex.wrapS = wrap;
        tex.wrapT = wrap == TextureWrap::Repeat ? TextureWrap::MirroredRepeat : wrap;
        const glm::vec2 uv0(-0.6f, 1.3f), uv1(1.7f, -0.4f);
        writeGltf(dir / "s.gltf", quadDoc(tex, uv0, uv1), GltfContainer::Embedded);
        Diagnostics diag;
        Scene s = load(dir / "s.gltf", diag);
        std::vector<Material> mats = bindMaterials(s, {}, diag);
        Material& m = mats[0];
        m.color = glm::vec4(0.9f, 0.8f, 1.0f, 1);
        m.ambientColor = glm::vec4(0);
        m.enableSpecular = m.enableRim = m.enableOutline = false;
        m.shadowThreshold = 0.1f;
        m.shadowSmoothness = 0.01f;
        ThreadPool pool(2);
        Renderer r(pool);
        RenderOptions o;
        o.width = 120;
        o.height = 120;
        const Image out = r.render(s, mats, o);
        // Later frames find the image kept, and their vertices and uvs are then computed as
        // the main pass projects them. A frame in between, which decodes another image and so
        // computes its vertices in the vertex phase, of the quad moved and its texture offset,
        // leaves other vertices and uvs in the renderer's buffers: the last frame gives the
        // first one's pixels only if it computed its own.
        writeImage(dir / "d.png", checker(3, 3));
        Scene moved = s;
        moved.meshes[0].worldFromObject =
            glm::translate(glm::mat4(1), glm::vec3(0.07f, -0.05f, 0)) * s.meshes[0].worldFromObject;
        moved.materialSlots.resize(3, moved.materialSlots[0]);
        moved.meshes[0].materialSlot = 1;
        std::vector<Material> between3(3, mats[0]);
        between3[1].mainTex->offset += glm::vec2(0.3f, 0.2f);
        between3[2].mainTex->gltfImage = -1;
        between3[2].mainTex->path = dir / "d.png";
        const Image between = r.render(moved, between3, o);
        EXPECT_NE(between.rgba, out.rgba) << "wrap " << toString(wrap);
        RenderStats stats;
        EXPECT_EQ(r.render(s, mats, o, &stats).rgba, out.rgba) << "wrap " << toString(wrap);
        EXPECT_EQ(stats.textureMs, 0.0) << "decoded again, so not the kept path";

        auto texel = [&](int i, int j, int c) {
            auto wrapIndex = [](int k, int n, TextureWrap w) {
                if (w == TextureWrap::ClampToEdge) return std::clamp(k, 0, n - 1);
                if (w == TextureWrap::Repeat) return ((k % n) + n) % n;
                const int p = ((k % (2 * n)) + 2 * n) % (2 * n);
                return p < n ? p : 2 * n - 1 - p;
            };
            return img.at(wrapIndex(i, img.width, tex.wrapS),
                          wrapIndex(j, img.height, tex.wrapT))[c] /
                   255.0;
        };
        const double t = std::tan(0.45);
        int checked = 0, off = 0;
        for (int y = 0; y < o.height; ++y)
            for (int x = 0; x < o.width; ++x) {
                const double X = (2.0 * (x + 0.5) / o.width - 1) * t * 3;
                const double Y = (1 - 2.0 * (y + 0.5) / o.height) * t * 3;
                const double pixel = 2 * t * 3 / o.width;
                if (std::abs(X) > 1 - 1.5 * pixel || std::abs(Y) > 1 - 1.5 * pixel) continue;
                const double u = uv0.x + (X + 1) / 2 * (uv1.x - uv0.x);
                const double v = uv0.y + (Y + 1) / 2 * (uv1.y - uv0.y);
                const double fx = u * img.width - 0.5, fy = v * img.height - 0.5;
                const int i = static_cast<int>(std::floor(fx)),
                          j = static_cast<int>(std::floor(fy));
                const double ax = fx - i, ay = fy - j;
                for (int c = 0; c < 3; ++c) {
                    const double tex00 = texel(i, j, c), tex10 = texel(i + 1, j, c);
                    const double tex01 = texel(i, j + 1, c), tex11 = texel(i + 1, j + 1, c);
                    const double sampled = (1 - ay) * ((1 - ax) * tex00 + ax * tex10) +
                                           ay * ((1 - ax) * tex01 + ax * tex11);
                    const double want = std::min(1.0, m.color[c] * sampled);
                    off += std::abs(out.at(x, y)[c] - want) > 1e-3;
                }
                ++checked;
            }
        EXPECT_GT(checked, 6000);
        EXPECT_EQ(off, 0) << "wrap " << toString(wrap);
    }
}

// A cache kept across frames decodes an image once, again when its file changes, and drops
// what a frame did not ask for; an embedded image is known by its bytes, not its index.
TEST(TextureCacheAcrossFrames, DecodesOnceAgainOnChangeAndDropsWhatIsNotAsked) {
    TempDir dir;
    writeImage(dir / "c.png", checker(4, 4));
    Scene scene;
    TextureRef file;
    file.path = dir / "c.png";
    file.referencedBy = "test";
    TextureCache cache;
    EXPECT_EQ(cache.get(file, scene).width, 4);
    cache.endFrame();
    EXPECT_EQ(cache.get(file, scene).width, 4);
    cache.endFrame();
    EXPECT_EQ(cache.decodes(), 1u);
    writeImage(dir / "c.png", checker(8, 2));  // another size: another file
    EXPECT_EQ(cache.get(file, scene).width, 8);
    EXPECT_EQ(cache.decodes(), 2u);
    cache.endFrame();
    cache.endFrame();  // a frame without it
    EXPECT_EQ(cache.get(file, scene).width, 8);
    EXPECT_EQ(cache.decodes(), 3u);

    SceneImage image;
    image.name = "image 0";
    image.mimeType = "image/png";
    image.bytes = readTextFile(dir / "c.png");
    scene.images = {image};
    TextureRef embedded;
    embedded.gltfImage = 0;
    embedded.referencedBy = "test";
    EXPECT_EQ(cache.get(embedded, scene).width, 8);
    EXPECT_EQ(cache.get(embedded, scene).width, 8);
    EXPECT_EQ(cache.decodes(), 4u);
    writeImage(dir / "d.png", checker(4, 4));
    scene.images[0].bytes = readTextFile(dir / "d.png");
    EXPECT_EQ(cache.get(embedded, scene).width, 4) << "same index, other bytes";
    EXPECT_EQ(cache.decodes(), 5u);

    // kept(): what get() would give without decoding, or null; it never decodes, and keeps
    // what it finds for the frame as get() does.
    EXPECT_NE(cache.kept(embedded, scene), nullptr);
    writeImage(dir / "e.png", checker(2, 6));
    scene.images[0].bytes = readTextFile(dir / "e.png");
    EXPECT_EQ(cache.kept(embedded, scene), nullptr) << "bytes never decoded";
    EXPECT_EQ(cache.decodes(), 5u);
    EXPECT_EQ(cache.get(embedded, scene).width, 2);
    EXPECT_EQ(cache.kept(embedded, scene), &cache.get(embedded, scene));
    EXPECT_EQ(cache.decodes(), 6u);
    cache.endFrame();
    EXPECT_NE(cache.kept(embedded, scene), nullptr);
    cache.endFrame();  // kept() asked for it: still there
    EXPECT_NE(cache.kept(embedded, scene), nullptr);
    EXPECT_EQ(cache.decodes(), 6u);

    // Two slots of one frame name the same file, which changes between their lookups: what
    // the first was given stays valid until the frame ends (the sanitizer build reads it).
    EXPECT_EQ(cache.get(file, scene).width, 8);
    cache.endFrame();
    const Texture* first = cache.kept(file, scene);
    ASSERT_NE(first, nullptr);
    writeImage(dir / "c.png", checker(3, 5));
    EXPECT_EQ(cache.kept(file, scene), nullptr) << "changed since";
    EXPECT_EQ(cache.get(file, scene).width, 3);
    EXPECT_EQ(first->width, 8);
    EXPECT_EQ(first->at(7, 1)[0], (20 + 7 * 30) * (1.0f / 255));  // checker(8, 2)'s texel
    cache.endFrame();
}
