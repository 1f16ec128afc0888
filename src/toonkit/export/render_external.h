#pragma once
// Rendering an exported scene with the real POV-Ray or Blender, under a timeout, in a private
// temporary folder. Failures throw toonkit::Error (ErrorKind::External) that say which renderer
// failed and why, with the last lines of its log.

#include <string>
#include <vector>

namespace toonkit {

struct ExternalRender {
    double seconds = 0;
    std::string summary;
};

// povray +I<scene> +O<image> +W +H -D -A, run in the scene's folder.
ExternalRender renderPov(const std::string& scenePath, const std::string& imagePath, int width, int height,
                         double timeoutSeconds);

// blender -b --factory-startup --python-exit-code 1 -P <script> -- -o <image>
ExternalRender renderBlender(const std::string& scriptPath, const std::string& imagePath, double timeoutSeconds);

std::string shellQuote(const std::vector<std::string>& argv);

// Whether POV-Ray and Blender run in a bubblewrap sandbox (bwrap installed and working): only
// their private folder is writable, and they have no network.
bool externalRenderersSandboxed();

}  // namespace toonkit
