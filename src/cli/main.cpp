// toonkit: HBToon materials from Unity or JSON, rendered by toonkit's rasterizer,
// exported to Blender and POV-Ray, and checked against both.

#include <iostream>
#include <vector>

#include "cli/common.h"
#include "toonkit/util/error.h"

int main(int argc, char** argv) {
    using namespace toonkit;
    CLI::App app{"toonkit: one toon shading model (Unity's HBToon), three renderers that agree",
                 "toonkit"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "toonkit 0.1.0 (built for " TOONKIT_ARCH_LEVEL ")");
    std::vector<cli::Command> commands = {cli::addRenderCommand(app),  cli::addDiffCommand(app),
                                          cli::addExportCommand(app),  cli::addValidateCommand(app),
                                          cli::addConvertCommand(app), cli::addReportCommand(app)};
    std::string active = "toonkit";
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::string name = "toonkit";
        for (auto* sub : app.get_subcommands()) name = "toonkit " + sub->get_name();
        std::cerr << name << ": " << e.what() << "\nRun '" << name << " --help' for usage.\n";
        return 2;
    }
    for (auto& c : commands) {
        if (!c.app->parsed()) continue;
        active = "toonkit " + c.app->get_name();
        try {
            return c.run();
        } catch (const Error& e) {
            std::cerr << active << ": " << e.what() << "\n";
            if (e.kind() == ErrorKind::Usage) {
                std::cerr << "Run '" << active << " --help' for usage.\n";
                return 2;
            }
            return 1;
        } catch (const std::bad_alloc&) {
            std::cerr << active << ": out of memory\n";
            return 1;
        } catch (const std::exception& e) {
            std::cerr << active << ": " << e.what() << "\n";
            return 1;
        }
    }
    return 2;
}
