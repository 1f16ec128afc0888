// Writes the issue-15 test scenes into a folder: a skinned, animated column over a ground
// plane (posed with --time), and a ball over a ground plane seen by an orthographic camera.
// Run by CTest before the golden and end-to-end cases that read them.

#include <cstdio>
#include <filesystem>

#include "gltf_doc.h"
#include "toonkit/image/image.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/util/fileutil.h"

using namespace toonkit;
using namespace toonkit::testing;

namespace {

void addGround(Doc& d, float half) {
    MeshData g = makePlane(half);
    d.j["materials"].push_back(
        {{"name", "Ground"},
         {"pbrMetallicRoughness",
          {{"baseColorFactor", {0.4, 0.6, 0.4, 1}}, {"metallicFactor", 0}}}});
    int m = d.mesh({{"POSITION", d.vec3(g.positions, true)}, {"NORMAL", d.vec3(g.normals)}},
                   d.indices(g.indices));
    d.j["meshes"][m]["primitives"][0]["material"] = static_cast<int>(d.j["materials"].size() - 1);
    d.node({{"name", "Ground"}, {"mesh", m}, {"translation", {0.5, -1, 0}}});
}

void skinnedAnimated(const std::string& path) {
    BentColumn bc;
    // Fine enough that HBToon's un-normalised normal interpolation (which Blender and POV-Ray
    // do not share) stays below the comparison's thresholds.
    bc.column = makeColumn(0.3f, 2, 16, 64);
    bc.angle = 0;  // the stored pose is straight; the animation bends it
    Doc d = bc.doc();
    // Joint1 (node 0) turns about z from 0 to 60 degrees over 2 s, LINEAR (slerp).
    std::vector<float> times = {0, 2};
    glm::quat q1 = glm::angleAxis(glm::radians(60.0f), glm::vec3(0, 0, 1));
    std::vector<float> rot = {0, 0, 0, 1, q1.x, q1.y, q1.z, q1.w};
    int t = d.accessor(times, 5126, "SCALAR", 2);
    d.j["accessors"][t]["min"] = {0};
    d.j["accessors"][t]["max"] = {2};
    int r = d.accessor(rot, 5126, "VEC4", 2);
    d.j["animations"] = json::array(
        {{{"name", "Bend"},
          {"samplers", json::array({{{"input", t}, {"output", r}}})},
          {"channels",
           json::array({{{"sampler", 0}, {"target", {{"node", 0}, {"path", "rotation"}}}}})}}});
    addGround(d, 2.5f);
    d.perspective({2.2, 1.2, 4.2}, {0.3, 0.1, 0}, 0.75f, 0.1f);
    d.light({1, 2, 1.2f});
    d.write(path);
}

void orthographic(const std::string& path) {
    Doc d;
    MeshData ball = makeUvSphere(0.6f, 48, 24);
    d.node({{"name", "Ball"},
            {"mesh",
             d.mesh({{"POSITION", d.vec3(ball.positions, true)}, {"NORMAL", d.vec3(ball.normals)}},
                    d.indices(ball.indices))},
            {"translation", {0, 0.6, 0}}});
    addGround(d, 2);
    d.j["nodes"].back()["translation"] = {0, 0, 0};
    const glm::dvec3 target(0, 0.4, 0), toEye = glm::normalize(glm::dvec3(1, 0.8, 1.5));
    d.camera(target + toEye * 6.0, target,
             {{"name", "Ortho"},
              {"type", "orthographic"},
              {"orthographic", {{"xmag", 2.0}, {"ymag", 1.5}, {"znear", 0.1}, {"zfar", 20}}}});
    d.light({1, 2, 1.5f});
    d.write(path);
}

// An 8×8 texture whose every texel differs: red runs with x, green with y, blue is a
// checker, so a texture placed wrong (flipped, shifted, wrapped the wrong way) shows.
Image8 checkerGradient(int w, int h) {
    Image8 im(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            uint8_t* p = im.at(x, y);
            p[0] = quantize8((x + 0.5f) / w);
            p[1] = quantize8((y + 0.5f) / h);
            p[2] = (x + y) % 2 ? 230 : 25;
            p[3] = 255;
        }
    return im;
}

// Issue 16: textured quads for every wrap mode, image storage, KHR_texture_transform and a
// second uv set, and a textured ball in front casting its shadow on them (outlined by the
// material bound to it). The texture is also written beside the scene as checker.png.
void textured(const std::filesystem::path& dir) {
    const std::string png = (dir / "checker.png").string();
    writeImage(png, checkerGradient(8, 8));
    const std::string pngBytes = readTextFile(png);
    Image8 ballTex(16, 8);
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 16; ++x) {
            uint8_t* p = ballTex.at(x, y);
            p[0] = static_cast<uint8_t>(40 + x * 13);
            p[1] = static_cast<uint8_t>(220 - y * 25);
            p[2] = (x / 2 + y / 2) % 2 ? 200 : 60;
            p[3] = 255;
        }
    writeImage((dir / "ball_texture.png").string(), ballTex);

    GltfDoc doc;
    doc.generator = "toonkit gen_content (textured)";
    auto quad = [&](const std::string& name, glm::vec3 at, MeshData mesh, GltfTexture tex) {
        doc.meshes.push_back(std::move(mesh));
        GltfNode n;
        n.name = name;
        n.mesh = static_cast<int>(doc.meshes.size() - 1);
        n.material = name;
        n.baseColor = glm::vec4(1);
        n.translation = at;
        n.baseColorTexture = std::move(tex);
        doc.nodes.push_back(n);
    };
    const glm::vec2 lo(-0.5f, 1.5f), hi(1.5f, -0.5f);  // two periods across, V downward
    GltfTexture file;
    file.uri = "checker.png";
    quad("Repeat", {-2.1f, 1.05f, 0}, makeQuad(1, lo, hi), file);
    GltfTexture clamp;
    clamp.storage = GltfTexture::Storage::DataUri;
    clamp.bytes = pngBytes;
    clamp.wrapS = clamp.wrapT = TextureWrap::ClampToEdge;
    quad("Clamp", {0, 1.05f, 0}, makeQuad(1, lo, hi), clamp);
    GltfTexture mirror;
    mirror.storage = GltfTexture::Storage::BufferView;
    mirror.bytes = pngBytes;
    mirror.wrapS = mirror.wrapT = TextureWrap::MirroredRepeat;
    quad("Mirror", {2.1f, 1.05f, 0}, makeQuad(1, lo, hi), mirror);
    GltfTexture mixed = file;  // mirror along u, clamp along v, on a KHR transform
    mixed.wrapS = TextureWrap::MirroredRepeat;
    mixed.wrapT = TextureWrap::ClampToEdge;
    mixed.transform = GltfTexture::Transform{{0.25f, 0.1f}, {1.5f, 0.75f}, 0.5f, std::nullopt};
    quad("Transform", {-2.1f, -1.05f, 0}, makeQuad(1, {0, 1}, {1, 0}), mixed);
    GltfTexture noSampler = file;
    noSampler.withSampler = false;  // the spec's default: repeat
    quad("NoSampler", {0, -1.05f, 0}, makeQuad(1, {0, 2}, {2, 0}), noSampler);
    // TEXCOORD_1 turns the texture a quarter; TEXCOORD_0 would sample one texel.
    MeshData second = makeQuad(1, {0, 1}, {1, 0});
    const auto set1 = second.texcoords[0];
    second.texcoords = {std::vector<glm::vec2>(4, glm::vec2(0.01f)),
                        {set1[1], set1[2], set1[3], set1[0]}};
    GltfTexture secondUv = file;
    secondUv.texCoord = 1;
    quad("SecondUv", {2.1f, -1.05f, 0}, second, secondUv);

    MeshData ball = makeUvSphere(0.55f, 48, 24);
    ball.texcoords = {{}};
    for (int r = 0; r <= 24; ++r)
        for (int sgm = 0; sgm <= 48; ++sgm) ball.texcoords[0].push_back({sgm / 48.0f, r / 24.0f});
    doc.meshes.push_back(ball);
    GltfNode b;
    b.name = "Ball";
    b.mesh = static_cast<int>(doc.meshes.size() - 1);
    b.material = "Ball";
    b.baseColor = glm::vec4(1, 0.9f, 0.8f, 1);  // baseColorFactor of a glTF-derived _Color
    b.translation = {-0.9f, 0.2f, 1.2f};
    GltfTexture bt;
    bt.uri = "ball_texture.png";
    b.baseColorTexture = bt;
    doc.nodes.push_back(b);
    doc.camera = GltfDoc::CameraNode{{0.4f, 0.3f, 7.5f}, {0, 0, 0}, 0.75f, 0.1f, std::nullopt};
    doc.light = GltfDoc::LightNode{glm::normalize(glm::vec3(-0.45f, 0.5f, 1.0f)), glm::vec3(1), 1};
    writeGltf((dir / "textured.gltf").string(), doc, GltfContainer::Embedded);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
        return 2;
    }
    const std::filesystem::path dir = argv[1];
    std::filesystem::create_directories(dir);
    skinnedAnimated((dir / "skinned_animated.gltf").string());
    orthographic((dir / "ortho.gltf").string());
    textured(dir);
    std::fprintf(stderr, "wrote %s/{skinned_animated,ortho}.gltf\n", argv[1]);
    return 0;
}
