#include "toonkit/util/error.h"

#include <iostream>

namespace toonkit {

std::string located(const std::string& file, int line, const std::string& what) {
    if (line > 0) return file + ":" + std::to_string(line) + ": " + what;
    return file + ": " + what;
}

void fail(const std::string& file, const std::string& what, int line) {
    throw Error(located(file, line, what), ErrorKind::Input);
}

void usageError(const std::string& what) { throw Error(what, ErrorKind::Usage); }

size_t Diagnostics::warningCount() const {
    size_t n = 0;
    for (const auto& e : entries) n += e.level == Level::Warning;
    return n;
}

bool Diagnostics::contains(const std::string& fragment) const {
    for (const auto& e : entries)
        if (e.message.find(fragment) != std::string::npos) return true;
    return false;
}

void Diagnostics::print(const std::string& prefix) const {
    for (const auto& e : entries)
        std::cerr << prefix << (e.level == Level::Warning ? ": warning: " : ": note: ") << e.message
                  << "\n";
}

}  // namespace toonkit
