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
ExternalRender runRenderer(const std::string& name, const std::vector<std::string>& argv,
                           const std::string& cwd, const std::string& producedImage,
                           const std::string& imagePath, const std::string& logPath, double timeout,
                           const std::vector<std::string>& environment) {
    ExternalRender r;
    // Asked here, not through the sandbox: bwrap would report a missing program as a failure.
    ProcessResult p;
    if (programOnPath(name))
        p = runProcess(argv, timeout, logPath, cwd, environment);
    else
        p.status = ProcessResult::Status::NotFound;
    // bwrap exits with 128 + the signal that killed the renderer.
    if (argv.front() == "bwrap" && p.status == ProcessResult::Status::Failed && p.exitCode > 128 &&
        p.exitCode < 160) {
        p.status = ProcessResult::Status::Crashed;
        p.signal = p.exitCode - 128;
    }
    r.seconds = p.seconds;
    if (p.status != ProcessResult::Status::Ok) {
        std::string msg = p.describe(name);
        if (p.status != ProcessResult::Status::NotFound)
            msg += "; last lines of its log:\n" + tailOfFile(logPath, 12);
        else
            msg += "; install it (Debian package '" + name + "')";
        throw Error(msg, ErrorKind::External);
    }
    std::error_code ec;
    if (!fs::exists(producedImage, ec) || fs::file_size(producedImage, ec) == 0)
        throw Error(name + " finished but wrote no image; last lines of its log:\n" +
                        tailOfFile(logPath, 12),
                    ErrorKind::External);
    writeFileAtomically(imagePath, [&](const std::string& tmp) {
        fs::copy_file(producedImage, tmp, fs::copy_options::overwrite_existing);
    });
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", p.seconds);
    r.summary =
        name + " rendered " + imagePath + " in " + buf + " s" +
        (externalRenderersSandboxed() ? "" : " (unsandboxed: install bubblewrap to confine it)");
    return r;
}

// The renderers run in a bubblewrap sandbox (Debian's `bubblewrap`): they see the system's
// folders and their input's folder read-only, their private folder read-write, and nothing
// else (no home, no /tmp); no network, and a session of their own (no terminal injection).
// POV-Ray 3.7's own [File I/O Security] is not enough: Debian's 3.7.0.10 lets #fopen write
// anywhere, even where its povray.conf permits only reading (measured).
const std::vector<std::string> kSystemFolders = {"/usr",  "/etc", "/opt",   "/bin",
                                                 "/sbin", "/lib", "/lib64", "/lib32"};

std::vector<std::string> sandboxPrefix(const std::string& inputFolder,
                                       const std::string& privateFolder, const std::string& cwd) {
    std::vector<std::string> out = {"bwrap"};
    for (const auto& f : kSystemFolders) {
        std::error_code ec;
        if (fs::is_symlink(f, ec))
            out.insert(out.end(), {"--symlink", fs::read_symlink(f, ec).string(), f});
        else
            out.insert(out.end(), {"--ro-bind-try", f, f});
    }
    if (!inputFolder.empty()) out.insert(out.end(), {"--ro-bind", inputFolder, inputFolder});
    out.insert(out.end(),
               {"--bind", privateFolder, privateFolder, "--dev", "/dev", "--proc", "/proc",
                "--unshare-all", "--die-with-parent", "--new-session", "--chdir", cwd, "--"});
    return out;
}

// Whether bwrap is on PATH now, and (asked once) whether it can make its namespaces here.
bool sandboxAvailable() {
    if (!programOnPath("bwrap")) return false;
    static const bool works = [] {
        TempFolder probe("toonkit-sandbox-probe");
        std::vector<std::string> argv = sandboxPrefix("", probe.path(), probe.path());
        argv.push_back("true");
        return runProcess(argv, 10, probe.file("log")).status == ProcessResult::Status::Ok;
    }();
    return works;
}

// The renderer is run by the absolute path PATH finds for it, with its folder visible in the
// sandbox too (a renderer installed in a home folder, or a test's stand-in).
std::vector<std::string> sandboxed(std::vector<std::string> argv, const std::string& inputFolder,
                                   const TempFolder& tmp, const std::string& cwd) {
    if (!sandboxAvailable()) return argv;
    std::vector<std::string> out = sandboxPrefix(inputFolder, tmp.path(), cwd);
    std::string program = findOnPath(argv.front());
    if (!program.empty()) {
        program = fs::absolute(program).string();
        std::string folder = fs::path(program).parent_path().string();
        out.insert(out.end() - 5, {"--ro-bind", folder, folder});  // before --chdir … --
        argv.front() = program;
    }
    out.insert(out.end(), argv.begin(), argv.end());
    return out;
}

}  // namespace

bool externalRenderersSandboxed() { return sandboxAvailable(); }

ExternalRender runRenderCommand(const std::string& program, const RenderCommand& command,
                                const TempFolder& privateFolder, const std::string& producedImage,
                                const std::string& imagePath, double timeoutSeconds) {
    const std::string cwd = command.workingDir.empty() ? privateFolder.path() : command.workingDir;
    return runRenderer(program, sandboxed(command.argv, command.inputFolder, privateFolder, cwd),
                       cwd, producedImage, imagePath, privateFolder.file(program + ".log"),
                       timeoutSeconds,
                       {"HOME=" + privateFolder.path(), "TMPDIR=" + privateFolder.path()});
}

}  // namespace toonkit
