#include "toonkit/util/fileutil.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "toonkit/util/error.h"
#include "toonkit/util/text.h"

namespace fs = std::filesystem;

namespace toonkit {

std::string readTextFile(const std::string& path) {
    std::error_code ec;
    if (!fs::exists(path, ec)) fail(path, "no such file");
    if (fs::is_directory(path, ec)) fail(path, "is a folder, not a file");
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(path, std::string("cannot open: ") + std::strerror(errno));
    // A regular file is read in one go into a string of its size: a stream's growing buffer
    // and its final copy touched three times the file's size (84 MB for a 28 MB .glb).
    const auto size = fs::is_regular_file(path, ec) ? fs::file_size(path, ec) : 0;
    if (!ec && size > 0) {
        std::string bytes(size, '\0');
        in.read(bytes.data(), static_cast<std::streamsize>(size));
        bytes.resize(static_cast<size_t>(in.gcount()));
        if (in.gcount() == static_cast<std::streamsize>(size) && in.peek() == EOF) return bytes;
        in.clear();
        in.seekg(0);
    }
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void writeFileAtomically(const std::string& path,
                         const std::function<void(const std::string&)>& write) {
    static std::atomic<unsigned> counter{0};
    fs::path target(path);
    fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
        fail(path, "output folder '" + dir.string() + "' does not exist");
    // The extension is kept so that writers that choose a format by extension still can. The
    // host name keeps two machines writing into one shared folder (a Slurm array) apart; the
    // stem is cut so that a target name near the 255-byte limit still has a temporary name.
    char host[65] = {};
    gethostname(host, sizeof host - 1);
    fs::path tmp =
        dir / (".tmp-" + truncateUtf8(target.stem().string(), 100) + "-" + fileNameStem(host, 32) +
               "-" + std::to_string(getpid()) + "-" + std::to_string(counter++) +
               truncateUtf8(target.extension().string(), 16));
    try {
        write(tmp.string());
    } catch (...) {
        fs::remove(tmp, ec);
        throw;
    }
    fs::rename(tmp, target, ec);
    if (ec) {
        fs::remove(tmp, ec);
        fail(path, "cannot write: " + ec.message());
    }
}

void writeTextFileAtomically(const std::string& path, const std::string& contents) {
    writeFileAtomically(path, [&](const std::string& tmp) {
        std::ofstream out(tmp, std::ios::binary);
        out << contents;
        out.close();
        if (!out) fail(path, std::string("cannot write: ") + std::strerror(errno));
    });
}

std::string pathRelativeTo(const std::string& baseDir, const std::string& file) {
    const fs::path p(file);
    return (p.is_absolute() || baseDir.empty() ? p : fs::path(baseDir) / p)
        .lexically_normal()
        .string();
}

std::string fileExtensionLower(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    return ext;
}

std::string fileStem(const std::string& path) { return fs::path(path).stem().string(); }

}  // namespace toonkit
