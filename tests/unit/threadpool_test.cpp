// The thread pool's loops: every index once, and an exception thrown by one call comes back
// from parallelFor() instead of ending the process.

#include "toonkit/util/threadpool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <new>
#include <stdexcept>
#include <vector>

using namespace toonkit;

TEST(ThreadPool, EveryIndexOnce) {
    for (unsigned threads : {1u, 2u, 5u}) {
        ThreadPool pool(threads);
        std::vector<std::atomic<int>> seen(1000);
        pool.parallelFor(seen.size(), [&](size_t i, unsigned t) {
            EXPECT_LT(t, threads);
            seen[i].fetch_add(1);
        });
        for (size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i].load(), 1) << i;
    }
}

TEST(ThreadPool, AnExceptionComesBackFromTheLoopAndThePoolGoesOn) {
    for (unsigned threads : {1u, 2u, 5u}) {
        ThreadPool pool(threads);
        std::atomic<int> calls{0};
        EXPECT_THROW(pool.parallelFor(10000,
                                      [&](size_t i, unsigned) {
                                          calls.fetch_add(1);
                                          if (i == 37) throw std::bad_alloc();
                                      }),
                     std::bad_alloc)
            << threads;
        // No more indices are handed out once one has thrown (a few may have started).
        EXPECT_LT(calls.load(), 10000) << threads;
        std::atomic<int> after{0};
        pool.parallelFor(64, [&](size_t, unsigned) { after.fetch_add(1); });
        EXPECT_EQ(after.load(), 64) << threads;
    }
}
