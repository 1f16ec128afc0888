#pragma once
// A glTF document assembled by hand for tests (skins, morph targets, animation, packed
// accessors, cameras): the unit tests and the test scene generator share it.

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "toonkit/scene/gltf_writer.h"

namespace toonkit::testing {

using nlohmann::json;

// A glTF document assembled by hand: one buffer, embedded as a data URI.
struct Doc {
    json j;
    std::vector<unsigned char> bin;

    Doc() {
        j["asset"] = {{"version", "2.0"}, {"generator", "toonkit gltf_content_test"}};
        j["materials"] =
            json::array({{{"name", "Toon"},
                          {"pbrMetallicRoughness",
                           {{"baseColorFactor", {0.8, 0.5, 0.3, 1}}, {"metallicFactor", 0}}}}});
        j["scene"] = 0;
        j["scenes"] = json::array({{{"nodes", json::array()}}});
        j["nodes"] = json::array();
        j["meshes"] = json::array();
        j["accessors"] = json::array();
        j["bufferViews"] = json::array();
    }
    int view(const void* data, size_t bytes, int stride = 0) {
        while (bin.size() % 4) bin.push_back(0);
        size_t offset = bin.size();
        bin.resize(offset + bytes);
        std::memcpy(bin.data() + offset, data, bytes);
        json v = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}};
        if (stride) v["byteStride"] = stride;
        j["bufferViews"].push_back(v);
        return static_cast<int>(j["bufferViews"].size() - 1);
    }
    template <class T>
    int accessor(const std::vector<T>& data, int componentType, const std::string& type,
                 size_t count, bool normalized = false, int stride = 0) {
        json a = {{"bufferView", view(data.data(), data.size() * sizeof(T), stride)},
                  {"componentType", componentType},
                  {"count", count},
                  {"type", type}};
        if (normalized) a["normalized"] = true;
        j["accessors"].push_back(a);
        return static_cast<int>(j["accessors"].size() - 1);
    }
    int vec3(const std::vector<glm::vec3>& v, bool withBounds = true) {
        std::vector<float> f;
        for (const auto& p : v) f.insert(f.end(), {p.x, p.y, p.z});
        int a = accessor(f, 5126, "VEC3", v.size());
        if (withBounds) {
            glm::vec3 lo(1e30f), hi(-1e30f);
            for (const auto& p : v) {
                lo = glm::min(lo, p);
                hi = glm::max(hi, p);
            }
            j["accessors"][a]["min"] = {lo.x, lo.y, lo.z};
            j["accessors"][a]["max"] = {hi.x, hi.y, hi.z};
        }
        return a;
    }
    int indices(const std::vector<uint32_t>& i) { return accessor(i, 5125, "SCALAR", i.size()); }
    int mesh(json attributes, int indexAccessor, json extra = json::object()) {
        json prim = {{"attributes", attributes}, {"material", 0}};
        if (indexAccessor >= 0) prim["indices"] = indexAccessor;
        prim.update(extra);
        j["meshes"].push_back({{"name", "Mesh" + std::to_string(j["meshes"].size())},
                               {"primitives", json::array({prim})}});
        return static_cast<int>(j["meshes"].size() - 1);
    }
    int node(json n, bool root = true) {
        j["nodes"].push_back(n);
        int i = static_cast<int>(j["nodes"].size() - 1);
        if (root) j["scenes"][0]["nodes"].push_back(i);
        return i;
    }
    void camera(glm::dvec3 eye, glm::dvec3 target, json cam) {
        if (!j.contains("cameras")) j["cameras"] = json::array();
        j["cameras"].push_back(cam);
        glm::dmat4 view = glm::lookAt(eye, target, glm::dvec3(0, 1, 0));
        glm::dquat q = glm::quat_cast(glm::inverse(glm::dmat3(view)));
        node({{"name", "CameraNode" + std::to_string(j["cameras"].size() - 1)},
              {"camera", j["cameras"].size() - 1},
              {"translation", {eye.x, eye.y, eye.z}},
              {"rotation", {q.x, q.y, q.z, q.w}}});
    }
    void perspective(glm::dvec3 eye, glm::dvec3 target, float yfov = 0.7f, float znear = 0.1f) {
        camera(eye, target,
               {{"type", "perspective"}, {"perspective", {{"yfov", yfov}, {"znear", znear}}}});
    }
    void light(glm::vec3 towards) {
        j["extensionsUsed"] = {"KHR_lights_punctual"};
        j["extensions"]["KHR_lights_punctual"]["lights"] =
            json::array({{{"type", "directional"}, {"intensity", 1}}});
        // The rotation taking +Z to `towards`.
        const glm::vec3 z(0, 0, 1), t = glm::normalize(towards);
        const glm::vec3 axis = glm::cross(z, t);
        glm::quat q = glm::length(axis) < 1e-6f
                          ? (t.z > 0 ? glm::quat(1, 0, 0, 0)
                                     : glm::angleAxis(glm::pi<float>(), glm::vec3(1, 0, 0)))
                          : glm::angleAxis(std::acos(glm::clamp(glm::dot(z, t), -1.0f, 1.0f)),
                                           glm::normalize(axis));
        node({{"name", "Sun"},
              {"rotation", {q.x, q.y, q.z, q.w}},
              {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
    }
    std::string write(const std::string& path) {
        static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        std::string b64;
        for (size_t i = 0; i < bin.size(); i += 3) {
            uint32_t n = uint32_t(bin[i]) << 16;
            if (i + 1 < bin.size()) n |= uint32_t(bin[i + 1]) << 8;
            if (i + 2 < bin.size()) n |= bin[i + 2];
            b64 += tbl[(n >> 18) & 63];
            b64 += tbl[(n >> 12) & 63];
            b64 += i + 1 < bin.size() ? tbl[(n >> 6) & 63] : '=';
            b64 += i + 2 < bin.size() ? tbl[n & 63] : '=';
        }
        json out = j;
        if (!bin.empty())
            out["buffers"] =
                json::array({{{"byteLength", bin.size()},
                              {"uri", "data:application/octet-stream;base64," + b64}}});
        if (out["accessors"].empty()) out.erase("accessors");
        if (out["bufferViews"].empty()) out.erase("bufferViews");
        std::ofstream(path) << out.dump(1);
        // TOONKIT_KEEP_TEST_GLTF=DIR keeps a copy of every file written, for the Khronos
        // validator (a person's check; the files are otherwise removed with their test).
        if (const char* keep = std::getenv("TOONKIT_KEEP_TEST_GLTF")) {
            static int serial = 0;
            std::string name = path.substr(path.find_last_of('/') + 1);
            std::ofstream(std::string(keep) + "/" + std::to_string(serial++) + "_" + name)
                << out.dump(1);
        }
        return path;
    }
};

// A column of `rings` + 1 rings of `seg` vertices from y = 0 to y = height, with outward
// normals: what skinning bends.
inline MeshData makeColumn(float radius, float height, int rings, int seg = 16) {
    MeshData m;
    for (int r = 0; r <= rings; ++r)
        for (int s = 0; s < seg; ++s) {
            float a = 2 * glm::pi<float>() * s / seg;
            m.positions.push_back({radius * std::cos(a), height * r / rings, radius * std::sin(a)});
            m.normals.push_back({std::cos(a), 0, std::sin(a)});
        }
    for (int r = 0; r < rings; ++r)
        for (int s = 0; s < seg; ++s) {
            uint32_t a = r * seg + s, b = r * seg + (s + 1) % seg, c = a + seg, d = b + seg;
            m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
        }
    return m;
}

// A column bent at y = 1 by joint 1 (a child of joint 0), rotated by `angle` about z; the
// skinned node carries a transform that must not apply. Vertices above y = 1 follow joint
// 1, below joint 0; the ring at y = 1 is split half and half across JOINTS_0 and JOINTS_1.
struct BentColumn {
    MeshData column = makeColumn(0.3f, 2, 8);
    float angle = glm::radians(30.0f);
    glm::vec3 rootOffset{0.5f, -1, 0};

    glm::mat4 joint1World() const {
        return glm::translate(glm::mat4(1), rootOffset) *
               glm::translate(glm::mat4(1), glm::vec3(0, 1, 0)) *
               glm::mat4_cast(glm::angleAxis(angle, glm::vec3(0, 0, 1)));
    }
    // The posed mesh, computed here without the skinning code.
    MeshData posed() const {
        MeshData m = column;
        const glm::mat4 j0 = glm::translate(glm::mat4(1), rootOffset);
        const glm::mat4 j1 = joint1World() * glm::translate(glm::mat4(1), glm::vec3(0, -1, 0));
        for (size_t v = 0; v < m.positions.size(); ++v) {
            const float y = column.positions[v].y;
            glm::mat4 M = y > 1.01f ? j1 : y < 0.99f ? j0 : (j0 + j1) * 0.5f;
            m.positions[v] = glm::vec3(M * glm::vec4(column.positions[v], 1));
            m.normals[v] =
                glm::normalize(glm::transpose(glm::inverse(glm::mat3(M))) * column.normals[v]);
        }
        return m;
    }
    Doc doc() const {
        Doc d;
        std::vector<uint8_t> j0, j1;
        std::vector<float> w0, w1;
        for (const auto& p : column.positions) {
            if (p.y > 1.01f || p.y < 0.99f) {
                j0.insert(j0.end(), {uint8_t(p.y > 1 ? 1 : 0), 0, 0, 0});
                w0.insert(w0.end(), {1, 0, 0, 0});
                j1.insert(j1.end(), {0, 0, 0, 0});
                w1.insert(w1.end(), {0, 0, 0, 0});
            } else {
                j0.insert(j0.end(), {0, 0, 0, 0});
                w0.insert(w0.end(), {0.5f, 0, 0, 0});
                j1.insert(j1.end(), {1, 0, 0, 0});
                w1.insert(w1.end(), {0.5f, 0, 0, 0});
            }
        }
        const size_t n = column.positions.size();
        int mesh = d.mesh({{"POSITION", d.vec3(column.positions, true)},
                           {"NORMAL", d.vec3(column.normals)},
                           {"JOINTS_0", d.accessor(j0, 5121, "VEC4", n)},
                           {"WEIGHTS_0", d.accessor(w0, 5126, "VEC4", n)},
                           {"JOINTS_1", d.accessor(j1, 5121, "VEC4", n)},
                           {"WEIGHTS_1", d.accessor(w1, 5126, "VEC4", n)}},
                          d.indices(column.indices));
        // Inverse bind matrices: joint 0 at the origin, joint 1 at y = 1.
        std::vector<float> ibm(32, 0);
        glm::mat4 b0(1), b1 = glm::translate(glm::mat4(1), glm::vec3(0, -1, 0));
        std::memcpy(ibm.data(), &b0[0][0], 64);
        std::memcpy(ibm.data() + 16, &b1[0][0], 64);
        int ia = d.accessor(ibm, 5126, "MAT4", 2);
        glm::quat q = glm::angleAxis(angle, glm::vec3(0, 0, 1));
        int joint1 = d.node(
            {{"name", "Joint1"}, {"translation", {0, 1, 0}}, {"rotation", {q.x, q.y, q.z, q.w}}},
            false);
        int joint0 = d.node({{"name", "Joint0"},
                             {"translation", {rootOffset.x, rootOffset.y, rootOffset.z}},
                             {"children", {joint1}}});
        d.j["skins"] = json::array({{{"joints", {joint0, joint1}}, {"inverseBindMatrices", ia}}});
        d.node({{"name", "Column"},
                {"mesh", mesh},
                {"skin", 0},
                {"translation", {10, 0, 0}},
                {"scale", {3, 3, 3}}});
        return d;
    }
};

inline Doc plainDoc(const MeshData& m, const char* name) {
    Doc d;
    d.node(
        {{"name", name},
         {"mesh", d.mesh({{"POSITION", d.vec3(m.positions, true)}, {"NORMAL", d.vec3(m.normals)}},
                         d.indices(m.indices))}});
    return d;
}

}  // namespace toonkit::testing
