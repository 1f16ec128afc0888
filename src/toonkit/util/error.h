#pragma once
// Errors and diagnostics. Every input error names its file (and line where there is one);
// the CLI catches toonkit::Error once, prints its message on one line, and exits.

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace toonkit {

// What kind of failure, so the CLI can map it to the documented exit codes.
enum class ErrorKind {
    Input,    // a file or value that cannot be used (exit 1)
    Usage,    // a command-line option that cannot be used (exit 2)
    External  // an external renderer that is missing, failed or hung (exit 1)
};

class Error : public std::runtime_error {
  public:
    explicit Error(std::string message, ErrorKind kind = ErrorKind::Input)
        : std::runtime_error(std::move(message)), kind_(kind) {}
    ErrorKind kind() const { return kind_; }

  private:
    ErrorKind kind_;
};

// "file:line: what" when the line is known, "file: what" otherwise.
std::string located(const std::string& file, int line, const std::string& what);
[[noreturn]] void fail(const std::string& file, const std::string& what, int line = 0);
[[noreturn]] void usageError(const std::string& what);

// Warnings and notes that a loader wants a person to see. Collected rather than printed,
// so a library caller (or a test) decides where they go.
struct Diagnostics {
    enum class Level { Note, Warning };
    struct Entry {
        Level level;
        std::string message;
    };
    std::vector<Entry> entries;

    void note(std::string message) { entries.push_back({Level::Note, std::move(message)}); }
    void warn(std::string message) { entries.push_back({Level::Warning, std::move(message)}); }
    size_t warningCount() const;
    bool contains(const std::string& fragment) const;
    // Prints "toonkit: warning: ..." / "toonkit: note: ..." lines to stderr.
    void print(const std::string& prefix = "toonkit") const;
};

}  // namespace toonkit
