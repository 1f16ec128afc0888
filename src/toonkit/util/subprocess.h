#pragma once
// Running the external renderers: a timeout, output captured to a log, and a result that
// says which of "missing", "crashed", "hung" or "failed" happened.

#include <string>
#include <vector>

namespace toonkit {

struct ProcessResult {
    enum class Status { Ok, NotFound, Failed, Crashed, TimedOut };
    Status status = Status::Ok;
    int exitCode = 0;
    int signal = 0;
    double seconds = 0;
    std::string logPath;
    std::string describe(const std::string& program) const;  // one line for a person
};

// Runs argv (argv[0] looked up on PATH) with stdout and stderr to `logPath`, killing its
// whole process group after `timeoutSeconds`. `environment` entries ("NAME=value") replace or
// add to this process's environment in the child.
ProcessResult runProcess(const std::vector<std::string>& argv, double timeoutSeconds,
                         const std::string& logPath, const std::string& workingDir = "",
                         const std::vector<std::string>& environment = {});

// The last `lines` lines of a text file, for error messages.
std::string tailOfFile(const std::string& path, int lines);

// argv as one shell command line, each word single-quoted where it needs to be.
std::string shellQuote(const std::vector<std::string>& argv);

// Whether `program` is on PATH, and the path PATH finds for it ("" if none).
bool programOnPath(const std::string& program);
std::string findOnPath(const std::string& program);

// A fresh private folder under $TMPDIR (or /tmp), removed with everything in it on destruction.
class TempFolder {
  public:
    explicit TempFolder(const std::string& prefix = "toonkit");
    ~TempFolder();
    TempFolder(const TempFolder&) = delete;
    TempFolder& operator=(const TempFolder&) = delete;
    const std::string& path() const { return path_; }
    std::string file(const std::string& name) const { return path_ + "/" + name; }
    void keep() { keep_ = true; }

  private:
    std::string path_;
    bool keep_ = false;
};

}  // namespace toonkit
