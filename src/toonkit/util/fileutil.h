#pragma once
#include <functional>
#include <string>

namespace toonkit {

// Reads a whole file; throws toonkit::Error naming the file if it cannot.
std::string readTextFile(const std::string& path);

// Writes through a temporary file in the same folder, then renames it over `path`, so a
// reader never sees a half-written file and a failed write leaves an existing file as it was.
// `write` receives the temporary path and must create that file.
void writeFileAtomically(const std::string& path,
                         const std::function<void(const std::string& tmpPath)>& write);
void writeTextFileAtomically(const std::string& path, const std::string& contents);

// `file` as written in a document in folder `baseDir`: kept when absolute (or when there is no
// folder), else joined to the folder; lexically normalised either way.
std::string pathRelativeTo(const std::string& baseDir, const std::string& file);

std::string fileExtensionLower(const std::string& path);
std::string fileStem(const std::string& path);

}  // namespace toonkit
