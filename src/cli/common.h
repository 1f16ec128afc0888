#pragma once
#include <CLI/CLI.hpp>
#include <functional>
#include <glm/glm.hpp>
#include <optional>
#include <string>
#include <vector>

#include "toonkit/material/material.h"
#include "toonkit/scene/scene.h"
#include "toonkit/util/memory.h"

namespace toonkit::cli {

// A subcommand: its parser, and what runs once the options are parsed and checked.
struct Command {
    CLI::App* app;
    std::function<int()> run;
};

Command addRenderCommand(CLI::App& root);
Command addDiffCommand(CLI::App& root);
Command addExportCommand(CLI::App& root);
Command addValidateCommand(CLI::App& root);
Command addConvertCommand(CLI::App& root);
Command addReportCommand(CLI::App& root);

// Options shared by every command that loads a scene.
struct SceneOptions {
    std::string scene;
    std::vector<std::string> materials;
    int width = 640, height = 480;
    std::optional<float> lightIntensity;
    std::string camera, animation;
    std::optional<double> time;
    // The options above as arguments again, for commands that reproduce a render.
    std::vector<std::string> poseArgs() const;
};
void addSceneOptions(CLI::App& app, SceneOptions& o);

struct LoadedScene {
    Scene scene;
    std::vector<Material> materials;
};
// Loads the scene and binds the materials, printing warnings, notes and the light rule. The
// meshes' topology is worked out on `pool`'s threads (without one, on a pool of every core).
// What loading freed (the file's buffers) stays with the process until the caller calls
// returnFreedMemory() (util/memory.h): a renderer reserves its buffers from it first.
LoadedScene loadSceneAndMaterials(const SceneOptions& o, const std::string& command,
                                  ThreadPool* pool = nullptr);

glm::vec3 parseBackground(const std::string& text);

}  // namespace toonkit::cli
