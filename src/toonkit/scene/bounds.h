#pragma once
// An axis-aligned box, grown point by point.

#include <glm/glm.hpp>
#include <limits>

namespace toonkit {

struct Bounds {
    glm::vec3 lo{std::numeric_limits<float>::max()};
    glm::vec3 hi{-std::numeric_limits<float>::max()};
    void extend(const glm::vec3& p) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    void extend(const Bounds& b) {
        lo = glm::min(lo, b.lo);
        hi = glm::max(hi, b.hi);
    }
    bool empty() const { return lo.x > hi.x; }
    glm::vec3 center() const { return (lo + hi) * 0.5f; }
    float radius() const { return glm::length(hi - lo) * 0.5f; }
};

}  // namespace toonkit
