#pragma once
// Vectors whose resize() leaves trivial elements uninitialised, for buffers that are written
// in full before they are read: the first touch of their memory then happens in the parallel
// loop that fills them, not in a single-threaded memset before it.

#include <memory>
#include <utility>
#include <vector>

namespace toonkit {

template <typename T>
struct NoInitAllocator : std::allocator<T> {
    template <typename U>
    struct rebind {
        using other = NoInitAllocator<U>;
    };
    NoInitAllocator() = default;
    template <typename U>
    NoInitAllocator(const NoInitAllocator<U>&) noexcept {}
    template <typename U>
    void construct(U* p) noexcept {
        ::new (static_cast<void*>(p)) U;
    }
    template <typename U, typename... Args>
    void construct(U* p, Args&&... args) {
        ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
};

template <typename T>
using NoInitVector = std::vector<T, NoInitAllocator<T>>;

}  // namespace toonkit
