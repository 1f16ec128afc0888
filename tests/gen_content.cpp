// Writes the issue-15 test scenes into a folder: a skinned, animated column over a ground
// plane (posed with --time), and a ball over a ground plane seen by an orthographic camera.
// Run by CTest before the golden and end-to-end cases that read them.

#include <cstdio>
#include <filesystem>

#include "gltf_doc.h"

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
    std::fprintf(stderr, "wrote %s/{skinned_animated,ortho}.gltf\n", argv[1]);
    return 0;
}
