#include "cli/common.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>

#include "toonkit/scene/scene_checks.h"
#include "toonkit/util/error.h"
#include "toonkit/util/memory.h"
#include "toonkit/util/threadpool.h"

namespace toonkit::cli {

void addSceneOptions(CLI::App& app, SceneOptions& o) {
    app.add_option("SCENE", o.scene, "glTF 2.0 scene (.gltf or .glb)")->required();
    app.add_option("--material", o.materials,
                   "NAME=FILE binds a Unity .mat or toonkit .json to the glTF material NAME; FILE "
                   "alone binds it "
                   "to every other material. Repeatable.")
        ->type_name("[NAME=]FILE")
        ->allow_extra_args(false)
        ->take_all();
    app.add_option("--width", o.width, "image width in pixels")->capture_default_str();
    app.add_option("--height", o.height, "image height in pixels")->capture_default_str();
    app.add_option(
        "--light-intensity", o.lightIntensity,
        "override the directional light's intensity (Unity units, 1 = Unity's default light)");
    app.add_option("--camera", o.camera,
                   "the glTF camera to use: its name, the name of its node, or its index (default: "
                   "the lowest-index "
                   "camera a node uses)");
    app.add_option(
        "--animation", o.animation,
        "the glTF animation to sample at --time: its name or index (default: the first)");
    app.add_option("--time", o.time,
                   "sample the animation at this time in seconds before skinning (default: the "
                   "pose the nodes store)");
}

std::vector<std::string> SceneOptions::poseArgs() const {
    std::vector<std::string> a;
    if (!camera.empty()) a.insert(a.end(), {"--camera", camera});
    if (!animation.empty()) a.insert(a.end(), {"--animation", animation});
    if (time) {
        std::ostringstream t;
        t.precision(17);
        t << *time;
        a.insert(a.end(), {"--time", t.str()});
    }
    return a;
}

namespace {
// toonkit keeps an orthographic camera's ymag and fits the width to the image, as it keeps a
// perspective camera's yfov; a file whose xmag/ymag is another aspect than the image's is told what
// was not followed.
void warnOrthographicAspect(const Camera& cam, const SceneOptions& o, const std::string& command) {
    if (!cam.orthographic) return;
    const double fileAspect = double(cam.xmag) / cam.ymag;
    const double imageAspect = double(o.width) / o.height;
    if (std::abs(fileAspect / imageAspect - 1) <= 0.01) return;
    char line[320];
    std::snprintf(line, sizeof line,
                  "toonkit %s: warning: the orthographic camera's xmag %g is not used: its "
                  "xmag/ymag is %.4g, the image's aspect %.4g; the view keeps ymag %g and is "
                  "%g wide (render at %d×%d for the file's view)\n",
                  command.c_str(), cam.xmag, fileAspect, imageAspect, cam.ymag,
                  2 * cam.ymag * imageAspect, o.width,
                  std::max(1, int(std::lround(o.width / fileAspect))));
    std::cerr << line;
}
}  // namespace

LoadedScene loadSceneAndMaterials(const SceneOptions& o, const std::string& command,
                                  ThreadPool* pool) {
    if (o.lightIntensity &&
        !(std::isfinite(*o.lightIntensity) && *o.lightIntensity >= 0 && *o.lightIntensity <= 1e6))
        usageError("--light-intensity must be a finite number between 0 and 1e6");
    Diagnostics diag;
    SceneLoadOptions lo;
    lo.lightIntensity = o.lightIntensity;
    if (o.time && !std::isfinite(*o.time)) usageError("--time must be a finite number of seconds");
    lo.camera = o.camera;
    lo.animation = o.animation;
    lo.time = o.time;
    std::optional<ThreadPool> ownPool;
    lo.pool = pool ? pool : &ownPool.emplace();
    LoadedScene out;
    out.scene = loadGltfScene(o.scene, lo, diag);
    out.materials = bindMaterials(out.scene, parseMaterialBindings(o.materials), diag);
    warnOversizedObjectOutlines(out.scene, out.materials, diag);
    diag.print("toonkit " + command);
    std::cerr << "toonkit " << command << ": light: " << out.scene.light.rule << "\n";
    std::cerr << "toonkit " << command << ": camera: " << out.scene.camera.rule << "\n";
    warnOrthographicAspect(out.scene.camera, o, command);
    return out;
}

glm::vec3 parseBackground(const std::string& text) {
    std::stringstream ss(text);
    std::string part;
    std::vector<float> v;
    while (std::getline(ss, part, ',')) {
        try {
            size_t used = 0;
            float f = std::stof(part, &used);
            if (used != part.size() || !std::isfinite(f) || f < 0 || f > 1)
                throw std::invalid_argument(part);
            v.push_back(f);
        } catch (const std::exception&) {
            usageError("--background " + text + ": each of R,G,B must be a number from 0 to 1");
        }
    }
    if (v.size() != 3)
        usageError("--background " + text + ": expected R,G,B, three numbers from 0 to 1");
    return {v[0], v[1], v[2]};
}

}  // namespace toonkit::cli
