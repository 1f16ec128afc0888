// Generates the bundled scenes in assets/ (and larger benchmark scenes on request).
//   toonkit_gen_assets OUTDIR            the small scenes
//   toonkit_gen_assets --bench OUTDIR    the 1M-triangle benchmark scenes (.glb)
#include <cmath>
#include <cstring>
#include <filesystem>
#include <glm/gtc/quaternion.hpp>
#include <iostream>
#include <utility>

#include "toonkit/scene/gltf_writer.h"
#include "toonkit/util/error.h"

using namespace toonkit;
namespace fs = std::filesystem;

namespace {

GltfDoc::LightNode sun() {
    return {glm::normalize(glm::vec3(0.45f, 0.8f, 0.35f)), glm::vec3(1.0f, 0.96f, 0.9f), 1.0f};
}

void sphereGround(const fs::path& dir) {
    GltfDoc d;
    d.meshes = {makeUvSphere(1.0f, 64, 40), makePlane(5.0f)};
    d.nodes = {{"Sphere", 0, "Ball", {1, 0.74f, 0.46f, 1}, {0, 1.05f, 0}},
               {"Ground", 1, "Ground", {0.55f, 0.75f, 0.45f, 1}, {0, 0, 0}}};
    d.camera = GltfDoc::CameraNode{{3.2f, 2.6f, 4.2f}, {0, 0.8f, 0}, 0.75f, 0.1f, 50.0f};
    d.light = sun();
    writeGltf((dir / "sphere_ground.gltf").string(), d, GltfContainer::Embedded);
}

void lowPoly(const fs::path& dir) {
    GltfDoc d;
    d.meshes = {makeIcosahedron(0.9f), makeBox({0.6f, 0.6f, 0.6f}), makePlane(4.0f)};
    d.nodes = {{"Rock", 0, "Crystal", {0.5f, 0.8f, 1.0f, 1}, {-0.8f, 0.9f, 0}},
               {"Crate",
                1,
                "Wood",
                {0.8f, 0.55f, 0.3f, 1},
                {1.0f, 0.6f, 0.3f},
                glm::angleAxis(glm::radians(30.0f), glm::vec3(0, 1, 0))},
               {"Ground", 2, "Ground", {0.6f, 0.6f, 0.65f, 1}, {0, 0, 0}}};
    d.camera = GltfDoc::CameraNode{{0.5f, 2.4f, 4.6f}, {0.1f, 0.6f, 0}, 0.7f, 0.1f, 40.0f};
    d.light = sun();
    writeGltf((dir / "lowpoly.gltf").string(), d, GltfContainer::Embedded);
}

void scales(const fs::path& dir) {
    GltfDoc d;
    d.meshes = {makeUvSphere(1.0f, 48, 32), makeTorus(1.0f, 0.35f, 48, 24), makePlane(6.0f)};
    d.nodes = {{"Small",
                0,
                "Toon",
                {0.9f, 0.3f, 0.3f, 1},
                {-2.0f, 0.35f, 0.5f},
                {1, 0, 0, 0},
                glm::vec3(0.35f)},
               {"Medium",
                0,
                "Toon",
                {0.9f, 0.3f, 0.3f, 1},
                {-0.6f, 0.7f, 0},
                {1, 0, 0, 0},
                glm::vec3(0.7f)},
               {"Large",
                0,
                "Toon",
                {0.9f, 0.3f, 0.3f, 1},
                {1.6f, 1.4f, -0.8f},
                {1, 0, 0, 0},
                glm::vec3(1.4f)},
               {"Ring",
                1,
                "Ring",
                {0.3f, 0.5f, 0.9f, 1},
                {0.2f, 0.5f, 1.6f},
                glm::angleAxis(glm::radians(20.0f), glm::vec3(1, 0, 0)),
                glm::vec3(0.6f)},
               {"Ground", 2, "Ground", {0.7f, 0.7f, 0.6f, 1}, {0, 0, 0}}};
    d.camera = GltfDoc::CameraNode{{0.0f, 3.2f, 7.0f}, {0, 0.7f, 0}, 0.7f, 0.1f, 60.0f};
    d.light = sun();
    writeGltf((dir / "scales.gltf").string(), d, GltfContainer::Embedded);
}

// The outline options: a rotated hard-edged cube (smooth normals close its hull), two
// spheres of different scale (world width), two of the same size at different distances
// (screen width). Each group has its own material name.
void outlines(const fs::path& dir) {
    GltfDoc d;
    d.meshes = {makeBox({0.5f, 0.5f, 0.5f}), makeUvSphere(1.0f, 48, 32), makePlane(8.0f)};
    glm::quat spin = glm::angleAxis(glm::radians(35.0f), glm::normalize(glm::vec3(0.3f, 1, 0.2f)));
    d.nodes = {{"Cube", 0, "CubeSmooth", {0.9f, 0.6f, 0.3f, 1}, {-1.8f, 0.7f, 0.6f}, spin},
               {"SmallWorld",
                1,
                "WorldWidth",
                {0.4f, 0.7f, 0.9f, 1},
                {-0.3f, 0.3f, 1.2f},
                {1, 0, 0, 0},
                glm::vec3(0.3f)},
               {"BigWorld",
                1,
                "WorldWidth",
                {0.4f, 0.7f, 0.9f, 1},
                {0.9f, 0.9f, 0.4f},
                {1, 0, 0, 0},
                glm::vec3(0.9f)},
               {"NearScreen",
                1,
                "ScreenWidth",
                {0.9f, 0.4f, 0.6f, 1},
                {1.5f, 0.45f, 2.0f},
                {1, 0, 0, 0},
                glm::vec3(0.45f)},
               {"FarScreen",
                1,
                "ScreenWidth",
                {0.9f, 0.4f, 0.6f, 1},
                {-0.8f, 0.45f, -3.0f},
                {1, 0, 0, 0},
                glm::vec3(0.45f)},
               {"Ground", 2, "Ground", {0.7f, 0.7f, 0.65f, 1}, {0, 0, 0}}};
    d.camera = GltfDoc::CameraNode{{0.5f, 2.6f, 6.0f}, {0, 0.6f, 0}, 0.7f, 0.1f, 60.0f};
    d.light = sun();
    writeGltf((dir / "outlines.gltf").string(), d, GltfContainer::Embedded);
}

// Issue #17: two smooth spheres from half the usual distance, where a highlight's place
// depends on the point (not one half vector per object) and the 64x40 sphere's unnormalised
// interpolated normals give the highlights their facets.
void closeSpheres(const fs::path& dir) {
    GltfDoc d;
    d.meshes = {makeUvSphere(1.0f, 64, 40), makePlane(6.0f)};
    d.nodes = {
        {"Sharp", 0, "CloseSharp", {1, 1, 1, 1}, {-1.1f, 1.0f, 0}},
        {"Soft", 0, "CloseSoft", {1, 1, 1, 1}, {1.1f, 0.8f, -0.4f}, {1, 0, 0, 0}, glm::vec3(0.8f)},
        {"Ground", 1, "Ground", {0.55f, 0.75f, 0.45f, 1}, {0, 0, 0}}};
    d.camera = GltfDoc::CameraNode{{-1.9f, 1.8f, 2.2f}, {-0.2f, 0.9f, 0}, 0.8f, 0.05f, 40.0f};
    d.light = GltfDoc::LightNode{glm::normalize(glm::vec3(-0.5f, 0.75f, 0.45f)),
                                 glm::vec3(1.0f, 0.97f, 0.92f), 1.0f};
    writeGltf((dir / "close_spheres.gltf").string(), d, GltfContainer::Embedded);
}

void bench(const fs::path& dir) {
    // ~1,000,000 triangles: 708 segments × 708 rings ≈ 2 × 708 × 707. The welded sphere and the
    // seamed one (as exporters write it) differ only in their vertices, not in the scene.
    const std::pair<const char*, MeshData (*)(float, int, int)> spheres[] = {
        {"sphere_1m.glb", makeUvSphere}, {"sphere_1m_seamed.glb", makeUvSphereSeamed}};
    for (const auto& [fileName, makeSphere] : spheres) {
        GltfDoc d;
        d.meshes = {makeSphere(1.0f, 708, 708), makePlane(6.0f)};
        d.nodes = {{"Sphere", 0, "Ball", {1, 0.74f, 0.46f, 1}, {0, 1.05f, 0}},
                   {"Ground", 1, "Ground", {0.55f, 0.75f, 0.45f, 1}, {0, 0, 0}}};
        d.camera = GltfDoc::CameraNode{{2.2f, 1.9f, 3.0f}, {0, 0.9f, 0}, 0.75f, 0.1f, 50.0f};
        d.light = sun();
        writeGltf((dir / fileName).string(), d, GltfContainer::Glb);
    }
}

}  // namespace

int main(int argc, char** argv) {
    try {
        if (argc == 3 && std::strcmp(argv[1], "--bench") == 0) {
            fs::create_directories(argv[2]);
            bench(argv[2]);
            return 0;
        }
        if (argc != 2) {
            std::cerr << "usage: toonkit_gen_assets [--bench] OUTDIR\n";
            return 2;
        }
        fs::create_directories(argv[1]);
        sphereGround(argv[1]);
        lowPoly(argv[1]);
        scales(argv[1]);
        outlines(argv[1]);
        closeSpheres(argv[1]);
    } catch (const Error& e) {
        std::cerr << "toonkit_gen_assets: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
