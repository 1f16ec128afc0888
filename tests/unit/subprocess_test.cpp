// util/subprocess: how an external renderer is run, and how each way it can fail is told apart.
#include "toonkit/util/subprocess.h"

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "test_paths.h"

using namespace toonkit;
namespace fs = std::filesystem;

TEST(Subprocess, OkAndItsOutputInTheLog) {
    TempDir dir;
    ProcessResult r =
        runProcess({"sh", "-c", "echo to-stdout; echo to-stderr >&2"}, 30, dir / "log.txt");
    EXPECT_EQ(r.status, ProcessResult::Status::Ok) << r.describe("sh");
    const std::string log = readFile(dir / "log.txt");
    EXPECT_NE(log.find("to-stdout"), std::string::npos) << log;
    EXPECT_NE(log.find("to-stderr"), std::string::npos) << log;
}

TEST(Subprocess, NonZeroExitIsFailedWithItsStatus) {
    TempDir dir;
    ProcessResult r = runProcess({"sh", "-c", "exit 3"}, 30, dir / "log.txt");
    EXPECT_EQ(r.status, ProcessResult::Status::Failed);
    EXPECT_EQ(r.exitCode, 3);
    EXPECT_NE(r.describe("sh").find("exit status 3"), std::string::npos) << r.describe("sh");
}

TEST(Subprocess, MissingProgramIsNotFound) {
    TempDir dir;
    ProcessResult r = runProcess({"toonkit-no-such-renderer"}, 30, dir / "log.txt");
    EXPECT_EQ(r.status, ProcessResult::Status::NotFound);
    EXPECT_NE(r.describe("toonkit-no-such-renderer").find("not installed"), std::string::npos);
    EXPECT_FALSE(programOnPath("toonkit-no-such-renderer"));
    EXPECT_TRUE(programOnPath("sh"));
}

TEST(Subprocess, CrashIsCrashedWithTheSignal) {
    TempDir dir;
    ProcessResult r = runProcess({"sh", "-c", "kill -SEGV $$"}, 30, dir / "log.txt");
    EXPECT_EQ(r.status, ProcessResult::Status::Crashed);
    EXPECT_EQ(r.signal, SIGSEGV);
    EXPECT_NE(r.describe("sh").find("crashed (signal 11"), std::string::npos) << r.describe("sh");
}

TEST(Subprocess, HangIsStoppedAtTheTimeoutWithItsChildren) {
    TempDir dir;
    const std::string pidFile = dir / "child.pid";
    const auto start = std::chrono::steady_clock::now();
    // The shell starts a child of its own: the whole process group must go. The timeout leaves
    // a loaded machine time to start both and write the pid (0.5 s did not, once, in a full
    // ctest -j2 beside Blender renders: the test failed after 0.61 s).
    ProcessResult r = runProcess({"sh", "-c", "sleep 60 & echo $! > '" + pidFile + "'; wait"}, 3.0,
                                 dir / "log.txt");
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_EQ(r.status, ProcessResult::Status::TimedOut);
    EXPECT_LT(seconds, 10.0);
    EXPECT_NE(r.describe("sh").find("did not finish within"), std::string::npos);
    std::ifstream in(pidFile);
    pid_t child = 0;
    ASSERT_TRUE(in >> child) << "the child wrote no pid";
    // Killed, the child is reparented to PID 1, which may take its time to reap it: a zombie
    // (state Z in /proc) is not running any more, though kill(pid, 0) still finds it.
    auto zombie = [](pid_t pid) {
        std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
        std::string line;
        if (!std::getline(stat, line)) return false;
        const size_t close = line.rfind(')');
        return close != std::string::npos && close + 2 < line.size() && line[close + 2] == 'Z';
    };
    bool gone = false;
    for (int i = 0; i < 100 && !gone; ++i) {
        gone = kill(child, 0) != 0 || zombie(child);
        if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_TRUE(gone) << "child " << child << " of the timed-out process is still running";
}

TEST(Subprocess, RunsInTheWorkingFolder) {
    TempDir dir;
    fs::create_directories(dir / "work");
    ProcessResult r = runProcess({"sh", "-c", "pwd"}, 30, dir / "log.txt", dir / "work");
    EXPECT_EQ(r.status, ProcessResult::Status::Ok);
    EXPECT_NE(readFile(dir / "log.txt").find(fs::canonical(dir / "work").string()),
              std::string::npos);
}

TEST(Subprocess, TailOfFileIsItsLastLines) {
    TempDir dir;
    std::ofstream(dir / "t.txt") << "one\ntwo\nthree\nfour\n";
    const std::string tail = tailOfFile(dir / "t.txt", 2);
    EXPECT_NE(tail.find("three"), std::string::npos) << tail;
    EXPECT_NE(tail.find("four"), std::string::npos) << tail;
    EXPECT_EQ(tail.find("two"), std::string::npos) << tail;
}

TEST(Subprocess, TempFolderIsRemovedUnlessKept) {
    std::string removed, kept;
    {
        TempFolder t("toonkit-test");
        removed = t.path();
        std::ofstream(t.file("x")) << "x";
        EXPECT_TRUE(fs::is_directory(removed));
    }
    EXPECT_FALSE(fs::exists(removed));
    {
        TempFolder t("toonkit-test");
        kept = t.path();
        t.keep();
    }
    EXPECT_TRUE(fs::is_directory(kept));
    fs::remove_all(kept);
}

TEST(Subprocess, ShellQuoteQuotesOnlyWhatNeedsIt) {
    EXPECT_EQ(shellQuote({"povray", "+Iscene.pov", "-D"}), "povray +Iscene.pov -D");
    EXPECT_EQ(shellQuote({"a b", "it's", ""}), "'a b' 'it'\\''s' ''");
    EXPECT_EQ(shellQuote({"$HOME;rm"}), "'$HOME;rm'");
}
