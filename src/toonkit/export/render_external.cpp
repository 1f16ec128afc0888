#include "toonkit/export/render_external.h"

#include <filesystem>

#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/validate/subprocess.h"

namespace fs = std::filesystem;

namespace toonkit {

std::string shellQuote(const std::vector<std::string>& argv) {
    std::string out;
    for (const auto& a : argv) {
        if (!out.empty()) out += ' ';
        bool plain = !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_./=+,:") == std::string::npos;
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

namespace {

// Runs a renderer that writes `producedImage`; moves it to `imagePath` only if it is complete.
ExternalRender runRenderer(const std::string& name, const std::vector<std::string>& argv, const std::string& cwd,
                           const std::string& producedImage, const std::string& imagePath, const std::string& logPath,
                           double timeout) {
    ExternalRender r;
    ProcessResult p = runProcess(argv, timeout, logPath, cwd);
    r.seconds = p.seconds;
    if (p.status != ProcessResult::Status::Ok) {
        std::string msg = p.describe(name);
        if (p.status != ProcessResult::Status::NotFound) msg += "; last lines of its log:\n" + tailOfFile(logPath, 12);
        else msg += "; install it (Debian package '" + name + "')";
        throw Error(msg, ErrorKind::External);
    }
    std::error_code ec;
    if (!fs::exists(producedImage, ec) || fs::file_size(producedImage, ec) == 0)
        throw Error(name + " finished but wrote no image; last lines of its log:\n" + tailOfFile(logPath, 12),
                    ErrorKind::External);
    writeFileAtomically(imagePath, [&](const std::string& tmp) {
        fs::copy_file(producedImage, tmp, fs::copy_options::overwrite_existing);
    });
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", p.seconds);
    r.summary = name + " rendered " + imagePath + " in " + buf + " s";
    return r;
}

}  // namespace

ExternalRender renderPov(const std::string& scenePath, const std::string& imagePath, int width, int height,
                         double timeoutSeconds) {
    TempFolder tmp("toonkit-pov");
    fs::path scene = fs::absolute(scenePath);
    std::string produced = tmp.file("render.png");
    // POV-Ray splits an option at spaces unless its value is in double quotes (a name with a
    // double quote in it cannot be passed at all). +UA: an alpha channel, the background's
    // transmit 1 giving alpha 0, as toonkit's and Blender's images have.
    const std::string name = scene.filename().string();
    if (name.find('"') != std::string::npos)
        throw Error(scenePath + ": POV-Ray cannot be given a scene file name with a double quote in it");
    std::vector<std::string> argv = {"povray", "+I\"" + name + "\"", "+O\"" + produced + "\"",
                                     "+W" + std::to_string(width), "+H" + std::to_string(height),
                                     "-D", "-A", "+FN8", "+UA", "-V", "-GS", "-GR"};
    return runRenderer("povray", argv, scene.parent_path().string(), produced, imagePath, tmp.file("povray.log"),
                       timeoutSeconds);
}

ExternalRender renderBlender(const std::string& scriptPath, const std::string& imagePath, double timeoutSeconds) {
    TempFolder tmp("toonkit-blender");
    std::string produced = tmp.file("render.png");
    std::vector<std::string> argv = {"blender", "-b", "--factory-startup", "--python-exit-code", "1",
                                     "-P", fs::absolute(scriptPath).string(), "--", "-o", produced};
    return runRenderer("blender", argv, tmp.path(), produced, imagePath, tmp.file("blender.log"), timeoutSeconds);
}

}  // namespace toonkit
