#pragma once
// Running a renderer's command line: under a timeout, its output to a log, in a given or a
// private temporary folder. Failures throw toonkit::Error (ErrorKind::External) that say
// which renderer failed and why, with the last lines of its log. Which command each
// renderer gets is in export/backends.h.

#include <string>
#include <vector>

namespace toonkit {

struct ExternalRender {
    double seconds = 0;
    std::string summary;
};

// A command line and the folder it runs in (empty: a private temporary folder).
struct RenderCommand {
    std::vector<std::string> argv;
    std::string workingDir;
};

// The command as a person would type it in a shell: "cd DIR && argv...", each word quoted
// where it needs to be.
std::string shellCommandLine(const RenderCommand& command);

// Runs `command` (writing `producedImage`) under `program`'s name in messages; moves
// `producedImage` to `imagePath` only if it is complete. `logPath` receives its output.
ExternalRender runRenderCommand(const std::string& program, const RenderCommand& command, const std::string& producedImage,
                                const std::string& imagePath, const std::string& logPath, double timeoutSeconds);

}  // namespace toonkit
