#include "toonkit/export/render_external.h"

#include <filesystem>

#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/subprocess.h"

namespace fs = std::filesystem;

namespace toonkit {

std::string shellCommandLine(const RenderCommand& c) {
    std::string line = shellQuote(c.argv);
    return c.workingDir.empty() ? line : "cd " + shellQuote({c.workingDir}) + " && " + line;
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

ExternalRender runRenderCommand(const std::string& program, const RenderCommand& command, const std::string& producedImage,
                                const std::string& imagePath, const std::string& logPath, double timeoutSeconds) {
    return runRenderer(program, command.argv, command.workingDir, producedImage, imagePath, logPath, timeoutSeconds);
}

}  // namespace toonkit
