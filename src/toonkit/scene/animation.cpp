#include <algorithm>
#include <cmath>
#include <glm/gtc/quaternion.hpp>

#include "toonkit/scene/deform.h"

namespace toonkit {

namespace {

// The value of one sampler at `time`, `n` components per keyframe value.
std::vector<double> sampleAt(const std::vector<float>& times, const std::vector<float>& values,
                             size_t n, const std::string& interpolation, bool rotation,
                             double time) {
    const size_t keys = times.size();
    const bool cubic = interpolation == "CUBICSPLINE";
    // Keyframe k's value (for CUBICSPLINE: in-tangent, value, out-tangent per key).
    auto value = [&](size_t k, int part) {
        std::vector<double> v(n);
        const size_t base = cubic ? (k * 3 + part) * n : k * n;
        for (size_t c = 0; c < n; ++c) v[c] = values[base + c];
        return v;
    };
    auto normalizeQuat = [&](std::vector<double> v) {
        if (rotation) {
            double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
            if (len > 0)
                for (auto& c : v) c /= len;
        }
        return v;
    };
    if (keys == 1 || time <= times.front()) return normalizeQuat(value(0, 1));
    if (time >= times.back()) return normalizeQuat(value(keys - 1, 1));
    size_t k =
        std::upper_bound(times.begin(), times.end(), static_cast<float>(time)) - times.begin();
    k = std::clamp<size_t>(k, 1, keys - 1) - 1;
    const double t0 = times[k], t1 = times[k + 1], td = t1 - t0;
    const double s = td > 0 ? std::clamp((time - t0) / td, 0.0, 1.0) : 0.0;
    if (interpolation == "STEP") return value(k, 1);
    if (cubic) {
        const auto v0 = value(k, 1), b0 = value(k, 2), a1 = value(k + 1, 0), v1 = value(k + 1, 1);
        const double s2 = s * s, s3 = s2 * s;
        std::vector<double> out(n);
        for (size_t c = 0; c < n; ++c)
            out[c] = (2 * s3 - 3 * s2 + 1) * v0[c] + (s3 - 2 * s2 + s) * td * b0[c] +
                     (-2 * s3 + 3 * s2) * v1[c] + (s3 - s2) * td * a1[c];
        return normalizeQuat(out);
    }
    const auto v0 = value(k, 1), v1 = value(k + 1, 1);
    if (rotation) {
        glm::dquat q0(v0[3], v0[0], v0[1], v0[2]), q1(v1[3], v1[0], v1[1], v1[2]);
        glm::dquat q = glm::slerp(glm::normalize(q0), glm::normalize(q1), s);  // shortest path
        q = glm::normalize(q);
        return {q.x, q.y, q.z, q.w};
    }
    std::vector<double> out(n);
    for (size_t c = 0; c < n; ++c) out[c] = v0[c] + (v1[c] - v0[c]) * s;
    return out;
}

}  // namespace

std::string applyAnimation(tinygltf::Model& model, const AnimationChoice& choice,
                           const std::string& path, Diagnostics& diag) {
    using namespace gltf_ct;
    if (!choice.time) {
        if (!choice.animation.empty())
            usageError("--animation " + choice.animation +
                       " needs --time SECONDS (without it the stored pose is shown)");
        if (!model.animations.empty())
            diag.note(path + ": the file has " + std::to_string(model.animations.size()) +
                      " animation(s); showing the pose the nodes store (use --time SECONDS and "
                      "--animation NAME|INDEX)");
        return "";
    }
    if (!std::isfinite(*choice.time)) usageError("--time must be a finite number of seconds");
    if (model.animations.empty())
        fail(path, "--time " + std::to_string(*choice.time) + ": the file has no animations");
    int index = -1;
    if (choice.animation.empty()) {
        index = 0;
    } else {
        for (size_t a = 0; a < model.animations.size(); ++a)
            if (model.animations[a].name == choice.animation) index = static_cast<int>(a);
        if (index < 0 && !choice.animation.empty() &&
            choice.animation.find_first_not_of("0123456789") == std::string::npos &&
            choice.animation.size() < 9) {
            index = std::stoi(choice.animation);
            if (index >= static_cast<int>(model.animations.size())) index = -1;
        }
        if (index < 0) {
            std::string names;
            for (size_t a = 0; a < model.animations.size(); ++a)
                names +=
                    (names.empty() ? "" : ", ") + std::to_string(a) +
                    (model.animations[a].name.empty() ? "" : " '" + model.animations[a].name + "'");
            fail(path, "--animation " + choice.animation +
                           ": no such animation (the file has: " + names + ")");
        }
    }
    const auto& anim = model.animations[index];
    const std::string label =
        "animation " + std::to_string(index) + (anim.name.empty() ? "" : " '" + anim.name + "'");
    AccessorReader reader(model, path);
    size_t applied = 0;
    // Written after every channel is sampled: two channels never see each other's result.
    std::vector<std::pair<size_t, std::vector<double>>> writes;
    std::vector<std::string> paths;
    for (size_t c = 0; c < anim.channels.size(); ++c) {
        const auto& ch = anim.channels[c];
        const std::string cl = label + " channel " + std::to_string(c);
        if (ch.target_node < 0) {
            // A target given by an extension (KHR_animation_pointer): nothing toonkit knows.
            diag.warn(path + ": " + cl + " has no target node (an extension's target?); ignored");
            continue;
        }
        if (ch.target_node >= static_cast<int>(model.nodes.size()))
            fail(path,
                 cl + " targets node " + std::to_string(ch.target_node) + ", which does not exist");
        if (ch.sampler < 0 || ch.sampler >= static_cast<int>(anim.samplers.size()))
            fail(path, cl + " refers to sampler " + std::to_string(ch.sampler) +
                           ", which does not exist");
        const auto& sm = anim.samplers[ch.sampler];
        const std::string& target = ch.target_path;
        const bool rotation = target == "rotation";
        if (target != "translation" && target != "rotation" && target != "scale" &&
            target != "weights") {
            diag.warn(path + ": " + cl + " animates '" + target +
                      "', which toonkit does not know; ignored");
            continue;
        }
        if (sm.interpolation != "LINEAR" && sm.interpolation != "STEP" &&
            sm.interpolation != "CUBICSPLINE")
            fail(path, cl + " has interpolation '" + sm.interpolation +
                           "' (the spec allows LINEAR, STEP, CUBICSPLINE)");
        auto& node = model.nodes[ch.target_node];
        if (node.matrix.size() == 16 && target != "weights") {
            diag.warn(path + ": " + cl + " animates node " + std::to_string(ch.target_node) +
                      ", which has a matrix (the spec forbids this); ignored");
            continue;
        }
        std::vector<float> times =
            reader.readFloats(sm.input, TINYGLTF_TYPE_SCALAR, {kFloat}, cl + " input");
        if (times.empty()) fail(path, cl + " has no keyframes");
        for (size_t k = 1; k < times.size(); ++k)
            if (!(times[k] > times[k - 1]))
                fail(path, cl + " input times are not strictly increasing (key " +
                               std::to_string(k) + ")");
        std::vector<float> values;
        size_t n;
        if (target == "weights") {
            values = reader.readFloats(sm.output, TINYGLTF_TYPE_SCALAR,
                                       {kFloat, kByte, kUByte, kShort, kUShort}, cl + " output");
            const size_t per = sm.interpolation == "CUBICSPLINE" ? 3 : 1;
            n = values.size() / (times.size() * per);
            if (n == 0 || n * times.size() * per != values.size())
                fail(path, cl + " output has " + std::to_string(values.size()) + " values for " +
                               std::to_string(times.size()) + " keyframes");
        } else {
            n = rotation ? 4 : 3;
            values =
                rotation
                    ? reader.readFloats(sm.output, TINYGLTF_TYPE_VEC4,
                                        {kFloat, kByte, kUByte, kShort, kUShort}, cl + " output")
                    : reader.readFloats(sm.output, TINYGLTF_TYPE_VEC3, {kFloat}, cl + " output");
            const size_t per = sm.interpolation == "CUBICSPLINE" ? 3 : 1;
            if (values.size() != times.size() * per * n)
                fail(path, cl + " output has " + std::to_string(values.size() / n) +
                               " elements for " + std::to_string(times.size()) + " keyframes" +
                               (per == 3 ? " (CUBICSPLINE: 3 each)" : ""));
        }
        writes.push_back({static_cast<size_t>(ch.target_node),
                          sampleAt(times, values, n, sm.interpolation, rotation, *choice.time)});
        paths.push_back(target);
        ++applied;
    }
    for (size_t w = 0; w < writes.size(); ++w) {
        auto& node = model.nodes[writes[w].first];
        const auto& v = writes[w].second;
        if (paths[w] == "translation")
            node.translation = v;
        else if (paths[w] == "rotation")
            node.rotation = v;
        else if (paths[w] == "scale")
            node.scale = v;
        else
            node.weights = v;
    }
    return label + " sampled at " + std::to_string(*choice.time) + " s (" +
           std::to_string(applied) + " channel(s))";
}

}  // namespace toonkit
