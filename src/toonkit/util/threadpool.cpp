#include "toonkit/util/threadpool.h"

#include <atomic>
#include <utility>

namespace toonkit {

ThreadPool::ThreadPool(unsigned threadCount) {
    if (threadCount == 0) threadCount = std::max(1u, std::thread::hardware_concurrency());
    threadCount_ = threadCount;
    for (unsigned t = 1; t < threadCount_; ++t) workers_.emplace_back([this, t] { workerLoop(t); });
}

ThreadPool::~ThreadPool() {
    {
        std::lock_guard lock(mutex_);
        stopping_ = true;
    }
    wake_.notify_all();
    for (auto& w : workers_) w.join();
}

void ThreadPool::runShare(unsigned threadIndex) {
    for (;;) {
        size_t i = next_.fetch_add(1, std::memory_order_relaxed);
        if (i >= jobCount_) break;
        try {
            (*job_)(i, threadIndex);
        } catch (...) {
            std::lock_guard lock(errorMutex_);
            if (!error_) error_ = std::current_exception();
            next_.store(jobCount_, std::memory_order_relaxed);  // hand out no more
        }
    }
}

// Parallel loops of a frame follow each other within microseconds, and waking a thread that
// sleeps in the kernel takes tens of them on a VM: waiters spin this long first.
constexpr int kSpins = 20000;

inline void pause() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
}

void ThreadPool::workerLoop(unsigned threadIndex) {
    uint64_t seen = 0;
    for (;;) {
        for (int i = 0; i < kSpins && published_.load(std::memory_order_acquire) == seen; ++i)
            pause();
        {
            std::unique_lock lock(mutex_);
            wake_.wait(lock, [&] { return stopping_ || generation_ != seen; });
            if (stopping_) return;
            seen = generation_;
        }
        runShare(threadIndex);
        if (busy_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
            std::lock_guard lock(mutex_);
            done_.notify_all();
        }
    }
}

void ThreadPool::parallelFor(size_t count, const std::function<void(size_t, unsigned)>& fn) {
    if (count == 0) return;
    if (workers_.empty() || count == 1) {
        for (size_t i = 0; i < count; ++i) fn(i, 0);
        return;
    }
    {
        std::lock_guard lock(mutex_);
        job_ = &fn;
        jobCount_ = count;
        next_.store(0);
        busy_.store(static_cast<unsigned>(workers_.size()), std::memory_order_relaxed);
        ++generation_;
        published_.store(generation_, std::memory_order_release);
    }
    wake_.notify_all();
    runShare(0);
    for (int i = 0; i < kSpins && busy_.load(std::memory_order_acquire) != 0; ++i) pause();
    std::unique_lock lock(mutex_);
    done_.wait(lock, [&] { return busy_.load(std::memory_order_acquire) == 0; });
    job_ = nullptr;
    lock.unlock();
    std::lock_guard errorLock(errorMutex_);
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

}  // namespace toonkit
