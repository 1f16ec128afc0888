#pragma once
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace toonkit {

// A fixed set of worker threads that run parallel loops. The calling thread takes part,
// so a pool of N threads uses N-1 workers. Results must not depend on which thread runs
// which index: callers write to disjoint memory per index.
class ThreadPool {
  public:
    explicit ThreadPool(unsigned threadCount = 0);  // 0: all hardware threads
    ~ThreadPool();
    ThreadPool(const ThreadPool&) = delete;
    ThreadPool& operator=(const ThreadPool&) = delete;

    unsigned threadCount() const { return threadCount_; }

    // Calls fn(i, threadIndex) for every i in [0, count), indices handed out dynamically.
    // When a call throws (out of memory, say), no further indices are handed out, the calls
    // running finish, and the first exception is rethrown here.
    void parallelFor(size_t count, const std::function<void(size_t, unsigned)>& fn);

  private:
    void workerLoop(unsigned threadIndex);
    void runShare(unsigned threadIndex);

    unsigned threadCount_;
    std::vector<std::thread> workers_;
    std::mutex mutex_;
    std::condition_variable wake_, done_;
    const std::function<void(size_t, unsigned)>* job_ = nullptr;
    size_t jobCount_ = 0;
    std::atomic<size_t> next_{0};
    std::atomic<unsigned> busy_{0};
    uint64_t generation_ = 0;
    std::atomic<uint64_t> published_{0};  // generation_, for the spin before sleeping
    bool stopping_ = false;
    std::mutex errorMutex_;
    std::exception_ptr error_;  // the job's first exception
};

// fn(first, count) over [0, n) in blocks of `block`, across the pool's threads when there is
// one (it may be null) and more than one block, else in order on this thread.
template <typename Fn>
void forBlocks(size_t n, size_t block, ThreadPool* pool, Fn&& fn) {
    const size_t blocks = (n + block - 1) / block;
    auto run = [&](size_t b, unsigned) { fn(b * block, std::min(block, n - b * block)); };
    if (pool && blocks > 1)
        pool->parallelFor(blocks, run);
    else
        for (size_t b = 0; b < blocks; ++b) run(b, 0);
}

}  // namespace toonkit
