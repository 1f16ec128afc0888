#include "toonkit/util/subprocess.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <thread>

#include "toonkit/util/error.h"

namespace toonkit {

std::string ProcessResult::describe(const std::string& program) const {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.1f", seconds);
    switch (status) {
        case Status::Ok:
            return program + " finished in " + buf + " s";
        case Status::NotFound:
            return program + " is not installed (not found on PATH)";
        case Status::Failed:
            return program + " failed with exit status " + std::to_string(exitCode) + " after " +
                   buf + " s";
        case Status::Crashed:
            return program + " crashed (signal " + std::to_string(signal) + ", " +
                   strsignal(signal) + ")";
        case Status::TimedOut:
            return program + " did not finish within " + std::string(buf) + " s and was stopped";
    }
    return program;
}

std::string findOnPath(const std::string& program) {
    if (program.find('/') != std::string::npos)
        return access(program.c_str(), X_OK) == 0 ? program : "";
    const char* path = std::getenv("PATH");
    if (!path) return "";
    std::string p = path;
    size_t start = 0;
    while (start <= p.size()) {
        size_t end = p.find(':', start);
        if (end == std::string::npos) end = p.size();
        std::string dir = p.substr(start, end - start);
        if (!dir.empty() && access((dir + "/" + program).c_str(), X_OK) == 0)
            return dir + "/" + program;
        start = end + 1;
    }
    return "";
}

bool programOnPath(const std::string& program) { return !findOnPath(program).empty(); }

namespace {

// The child's environment, built before fork(): after it, only async-signal-safe calls.
std::vector<std::string> childEnvironment(const std::vector<std::string>& overrides) {
    std::vector<std::string> env;
    for (char** e = environ; *e; ++e) {
        std::string entry = *e;
        std::string name = entry.substr(0, entry.find('='));
        bool replaced = false;
        for (const auto& o : overrides) replaced |= o.compare(0, name.size() + 1, name + "=") == 0;
        if (!replaced) env.push_back(std::move(entry));
    }
    env.insert(env.end(), overrides.begin(), overrides.end());
    return env;
}

}  // namespace

ProcessResult runProcess(const std::vector<std::string>& argv, double timeoutSeconds,
                         const std::string& logPath, const std::string& workingDir,
                         const std::vector<std::string>& environment) {
    ProcessResult r;
    r.logPath = logPath;
    if (argv.empty() || !programOnPath(argv[0])) {
        r.status = ProcessResult::Status::NotFound;
        return r;
    }
    std::vector<std::string> envStrings = childEnvironment(environment);
    std::vector<char*> envp;
    for (auto& e : envStrings) envp.push_back(e.data());
    envp.push_back(nullptr);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    auto start = std::chrono::steady_clock::now();
    pid_t pid = fork();
    if (pid < 0)
        throw Error(std::string("cannot start ") + argv[0] + ": " + std::strerror(errno),
                    ErrorKind::External);
    if (pid == 0) {
        setpgid(0, 0);
        int fd = open(logPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
            dup2(fd, 1);
            dup2(fd, 2);
            close(fd);
        }
        int devnull = open("/dev/null", O_RDONLY);
        if (devnull >= 0) dup2(devnull, 0);
        if (!workingDir.empty() && chdir(workingDir.c_str()) != 0) _exit(126);
        execvpe(args[0], args.data(), envp.data());
        _exit(127);
    }
    setpgid(pid, pid);
    int status = 0;
    for (;;) {
        pid_t w = waitpid(pid, &status, WNOHANG);
        r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (w == pid) break;
        if (r.seconds > timeoutSeconds) {
            kill(-pid, SIGKILL);
            waitpid(pid, &status, 0);
            r.status = ProcessResult::Status::TimedOut;
            return r;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    // Anything the process left running in its group goes too.
    kill(-pid, SIGKILL);
    if (WIFSIGNALED(status)) {
        r.status = ProcessResult::Status::Crashed;
        r.signal = WTERMSIG(status);
    } else if (WIFEXITED(status) && WEXITSTATUS(status) != 0) {
        r.status = WEXITSTATUS(status) == 127 ? ProcessResult::Status::NotFound
                                              : ProcessResult::Status::Failed;
        r.exitCode = WEXITSTATUS(status);
    }
    return r;
}

std::string tailOfFile(const std::string& path, int lines) {
    std::ifstream in(path);
    std::deque<std::string> last;
    std::string line;
    while (std::getline(in, line)) {
        last.push_back(line);
        if (static_cast<int>(last.size()) > lines) last.pop_front();
    }
    std::string out;
    for (const auto& l : last) out += "    | " + l + "\n";
    return out;
}

TempFolder::TempFolder(const std::string& prefix) {
    const char* base = std::getenv("TMPDIR");
    std::string tmpl = std::string(base && *base ? base : "/tmp") + "/" + prefix + "-XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (!mkdtemp(buf.data()))
        throw Error("cannot create a temporary folder in " + tmpl + ": " + std::strerror(errno));
    path_ = buf.data();
}

TempFolder::~TempFolder() {
    if (keep_) return;
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
}

std::string shellQuote(const std::vector<std::string>& argv) {
    std::string out;
    for (const auto& a : argv) {
        if (!out.empty()) out += ' ';
        bool plain =
            !a.empty() &&
            a.find_first_not_of(
                "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_./=+,:") ==
                std::string::npos;
        if (plain) {
            out += a;
        } else {
            out += '\'';
            for (char c : a) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
            out += '\'';
        }
    }
    return out;
}

}  // namespace toonkit
