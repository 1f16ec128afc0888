// Writes the issue-16 textured scenes into a folder, for the end-to-end cases where toonkit,
// Blender and POV-Ray must agree on albedo textures: checkers and gradients in distinct
// colours (misplacement shows), every wrap mode with uv outside [0, 1], a KHR_texture_transform
// on a second uv set, cast shadows and outlines. Images are external files, data URIs and
// bufferViews; one RGBA image has fully transparent texels (alpha must stay ignored).

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "toonkit/image/image.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/util/fileutil.h"

using namespace toonkit;

namespace {

// A w x h image, texel (x, y) (row 0 at the top, as PNG stores it) = f(x, y).
template <class F>
Image8 image(int w, int h, F f) {
    Image8 img(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const glm::ivec4 c = f(x, y);
            for (int k = 0; k < 4; ++k) img.at(x, y)[k] = static_cast<uint8_t>(c[k]);
        }
    return img;
}

// Checkers of eight distinct colours, so a texel in the wrong place changes colour.
Image8 checker(int w, int h) {
    static const glm::ivec4 palette[] = {
        {230, 60, 50, 255},  {250, 200, 40, 255},  {60, 170, 80, 255}, {40, 110, 220, 255},
        {150, 70, 200, 255}, {240, 240, 240, 255}, {30, 30, 40, 255},  {250, 130, 190, 255}};
    return image(w, h, [](int x, int y) { return palette[(x + 3 * y) % 8]; });
}

// Red along x, blue along y, with transparent texels on the diagonal.
Image8 gradient(int w, int h) {
    return image(w, h, [w, h](int x, int y) {
        return glm::ivec4(40 + 200 * x / (w - 1), 90, 40 + 200 * y / (h - 1), x == y ? 0 : 255);
    });
}

std::string pngBytes(const std::string& dir, const std::string& name, const Image8& img) {
    const std::string path = dir + "/" + name;
    writeImage(path, img);
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// Spherical uv from the unit normal, scaled and offset so that it leaves [0, 1].
std::vector<glm::vec2> sphereUv(const MeshData& m, glm::vec2 scale, glm::vec2 offset) {
    std::vector<glm::vec2> uv;
    for (const auto& n : m.normals) {
        const float u = 0.5f + std::atan2(n.x, n.z) / (2 * float(M_PI));
        const float v = std::acos(std::clamp(n.y, -1.0f, 1.0f)) / float(M_PI);
        uv.push_back(glm::vec2(u, v) * scale + offset);
    }
    return uv;
}

// Planar uv from two position axes.
std::vector<glm::vec2> planarUv(const MeshData& m, int a, int b, float scale, glm::vec2 offset) {
    std::vector<glm::vec2> uv;
    for (const auto& p : m.positions) uv.push_back(glm::vec2(p[a], p[b]) * scale + offset);
    return uv;
}

// Each face of a box gets its own planar uv (the two axes across it).
std::vector<glm::vec2> boxUv(const MeshData& m, float scale, glm::vec2 offset) {
    std::vector<glm::vec2> uv;
    for (size_t i = 0; i < m.positions.size(); ++i) {
        const glm::vec3 n = glm::abs(m.normals[i]), p = m.positions[i];
        glm::vec2 q = n.x > 0.5f   ? glm::vec2(p.z, p.y)
                      : n.y > 0.5f ? glm::vec2(p.x, p.z)
                                   : glm::vec2(p.x, p.y);
        uv.push_back(q * scale + offset);
    }
    return uv;
}

GltfTexture texture(GltfTexture::Storage storage, const std::string& uri, const std::string& bytes,
                    TextureWrap s, TextureWrap t) {
    GltfTexture tex;
    tex.storage = storage;
    tex.uri = uri;
    tex.bytes = bytes;
    tex.wrapS = s;
    tex.wrapT = t;
    return tex;
}

GltfDoc baseDoc() {
    GltfDoc d;
    d.camera = GltfDoc::CameraNode{{0.3f, 2.4f, 5.2f}, {0, 0.45f, 0}, 0.62f, 0.1f, 30.0f};
    d.light = GltfDoc::LightNode{glm::normalize(glm::vec3(0.45f, 0.8f, 0.4f)), {1, 0.97f, 0.9f}, 1};
    return d;
}

// Ground (repeat), a clamped ball, a mirrored ball and a box with clamp along s and mirror
// along t, over each other's shadows.
void wraps(const std::string& dir) {
    const std::string check = pngBytes(dir, "wraps_checker.png", checker(8, 8));
    const std::string grad = pngBytes(dir, "wraps_gradient.png", gradient(4, 4));
    const std::string odd = pngBytes(dir, "wraps_odd.png", checker(5, 3));
    GltfDoc d = baseDoc();
    MeshData ground = makePlane(3);
    ground.texcoords = {planarUv(ground, 0, 2, 0.55f, {0.2f, -0.35f})};
    MeshData ball = makeUvSphere(0.6f, 48, 32);
    ball.texcoords = {sphereUv(ball, {1.8f, 1.6f}, {-0.4f, -0.3f})};
    MeshData box = makeBox({0.45f, 0.45f, 0.45f});
    box.texcoords = {boxUv(box, 1.3f, {0.5f, 0.5f})};
    d.meshes = {ground, ball, box};
    d.nodes = {{"Ground", 0, "Ground", {1, 1, 1, 1}, {0, 0, 0}},
               {"ClampBall", 1, "ClampBall", {1, 1, 1, 1}, {-1.5f, 0.6f, 0.2f}},
               {"MirrorBall", 1, "MirrorBall", {0.9f, 1, 0.95f, 1}, {0.05f, 0.6f, -0.3f}},
               {"MixedBox", 2, "MixedBox", {1, 0.95f, 0.9f, 1}, {1.45f, 0.45f, 0.3f}}};
    d.nodes[0].baseColorTexture = texture(GltfTexture::Storage::External, "wraps_checker.png", "",
                                          TextureWrap::Repeat, TextureWrap::Repeat);
    d.nodes[1].baseColorTexture = texture(GltfTexture::Storage::DataUri, "", grad,
                                          TextureWrap::ClampToEdge, TextureWrap::ClampToEdge);
    d.nodes[2].baseColorTexture = texture(GltfTexture::Storage::BufferView, "", odd,
                                          TextureWrap::MirroredRepeat, TextureWrap::MirroredRepeat);
    d.nodes[3].baseColorTexture = texture(GltfTexture::Storage::External, "wraps_checker.png", "",
                                          TextureWrap::ClampToEdge, TextureWrap::MirroredRepeat);
    d.nodes[3].rotation = glm::angleAxis(0.5f, glm::vec3(0, 1, 0));
    writeGltf(dir + "/textured_wraps.gltf", d, GltfContainer::Embedded);
}

// KHR_texture_transform (offset, rotation, scale) that moves the ball onto its second uv set;
// the ground samples TEXCOORD_1 directly, its TEXCOORD_0 being a decoy.
void transformUv1(const std::string& dir) {
    const std::string check = pngBytes(dir, "transform_checker.png", checker(6, 4));
    GltfDoc d = baseDoc();
    MeshData ground = makePlane(3);
    ground.texcoords = {std::vector<glm::vec2>(ground.positions.size(), glm::vec2(0.5f)),
                        planarUv(ground, 0, 2, 0.4f, {0.1f, 0.3f})};
    MeshData ball = makeUvSphere(0.8f, 48, 32);
    ball.texcoords = {std::vector<glm::vec2>(ball.positions.size(), glm::vec2(0.1f)),
                      sphereUv(ball, {2, 1}, {0, 0})};
    d.meshes = {ground, ball};
    d.nodes = {{"Ground", 0, "Ground", {0.9f, 0.9f, 1, 1}, {0, 0, 0}},
               {"Ball", 1, "Ball", {1, 1, 1, 1}, {-0.2f, 0.8f, 0}}};
    GltfTexture g = texture(GltfTexture::Storage::External, "transform_checker.png", "",
                            TextureWrap::Repeat, TextureWrap::MirroredRepeat);
    g.texCoord = 1;
    d.nodes[0].baseColorTexture = g;
    GltfTexture b = texture(GltfTexture::Storage::External, "transform_checker.png", "",
                            TextureWrap::Repeat, TextureWrap::Repeat);
    b.transform = GltfTexture::Transform{{0.3f, -0.2f}, {1.5f, 2.5f}, 0.4f, 1};
    d.nodes[1].baseColorTexture = b;
    writeGltf(dir + "/textured_transform.gltf", d, GltfContainer::Embedded);
}

// A 128 x 128 texture of random colours seen from afar, so that a texel is smaller than a
// pixel: the model samples bilinear without mipmaps, which GPU filtering must not replace.
void minified(const std::string& dir) {
    uint32_t state = 12345;
    auto next = [&state] { return (state = state * 1664525u + 1013904223u) >> 24; };
    pngBytes(dir, "minified_noise.png",
             image(128, 128, [&](int, int) { return glm::ivec4(next(), next(), next(), 255); }));
    GltfDoc d = baseDoc();
    MeshData ground = makePlane(3);
    ground.texcoords = {planarUv(ground, 0, 2, 0.5f, {0.5f, 0.5f})};
    MeshData ball = makeUvSphere(0.8f, 48, 32);
    ball.texcoords = {sphereUv(ball, {1, 1}, {0, 0})};
    d.meshes = {ground, ball};
    d.nodes = {{"Ground", 0, "Ground", {1, 1, 1, 1}, {0, 0, 0}},
               {"Ball", 1, "Ball", {1, 1, 1, 1}, {-0.2f, 0.8f, 0}}};
    for (auto& n : d.nodes)
        n.baseColorTexture = texture(GltfTexture::Storage::External, "minified_noise.png", "",
                                     TextureWrap::Repeat, TextureWrap::ClampToEdge);
    writeGltf(dir + "/textured_minified.gltf", d, GltfContainer::Embedded);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: toonkit_gen_textured_scenes DIR\n");
        return 2;
    }
    std::filesystem::create_directories(argv[1]);
    wraps(argv[1]);
    transformUv1(argv[1]);
    minified(argv[1]);
    std::printf("wrote textured_wraps, textured_transform and textured_minified .gltf to %s\n",
                argv[1]);
    return 0;
}
