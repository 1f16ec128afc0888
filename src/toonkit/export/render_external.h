#pragma once
// Running a renderer's command line: under a timeout, its output to a log, in a given or a
// private temporary folder. Failures throw toonkit::Error (ErrorKind::External) that say
// which renderer failed and why, with the last lines of its log. Which command each
// renderer gets is in export/backends.h.

#include <string>
#include <vector>

#include "toonkit/util/subprocess.h"

namespace toonkit {

struct ExternalRender {
    double seconds = 0;
    std::string summary;
};

// A command line, the folder it runs in (empty: its private temporary folder) and the
// folder it reads its input from (visible, read-only, in the sandbox).
struct RenderCommand {
    std::vector<std::string> argv;
    std::string workingDir;
    std::string inputFolder;
};

// The command as a person would type it in a shell: "cd DIR && argv...", each word quoted
// where it needs to be.
std::string shellCommandLine(const RenderCommand& command);

// Runs `command` (writing `producedImage`) under `program`'s name in messages, in the
// bubblewrap sandbox when there is one, with `privateFolder` as its only writable folder,
// HOME and TMPDIR, and its log there; moves `producedImage` to `imagePath` only if it is
// complete.
ExternalRender runRenderCommand(const std::string& program, const RenderCommand& command,
                                const TempFolder& privateFolder, const std::string& producedImage,
                                const std::string& imagePath, double timeoutSeconds);

// renderExport() of the "pov" and "blender" backends (export/backends.h).
ExternalRender renderPov(const std::string& scenePath, const std::string& imagePath, int width,
                         int height, double timeoutSeconds);
ExternalRender renderBlender(const std::string& scriptPath, const std::string& imagePath,
                             double timeoutSeconds);

// Whether POV-Ray and Blender run in a bubblewrap sandbox (bwrap installed and working): only
// their private folder is writable, and they have no network.
bool externalRenderersSandboxed();

}  // namespace toonkit
