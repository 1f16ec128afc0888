#include "toonkit/validate/slurm.h"

#include <chrono>
#include <filesystem>
#include <set>
#include <sstream>
#include <thread>

#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/subprocess.h"
#include "toonkit/validate/plan_report.h"

namespace fs = std::filesystem;

namespace toonkit {

std::vector<std::string> splitShellWords(const std::string& text) {
    std::vector<std::string> out;
    std::string word;
    bool inWord = false;
    for (size_t i = 0; i < text.size(); ++i) {
        char c = text[i];
        if (c == ' ' || c == '\t' || c == '\n') {
            if (inWord) out.push_back(word);
            word.clear();
            inWord = false;
        } else if (c == '\'') {
            size_t end = text.find('\'', i + 1);
            if (end == std::string::npos) usageError("--slurm-args: unclosed single quote");
            word += text.substr(i + 1, end - i - 1);
            i = end;
            inWord = true;
        } else if (c == '"') {
            size_t j = i + 1;
            for (; j < text.size() && text[j] != '"'; ++j) {
                if (text[j] == '\\' && j + 1 < text.size() &&
                    std::string("\"\\$`").find(text[j + 1]) != std::string::npos)
                    ++j;
                word += text[j];
            }
            if (j >= text.size()) usageError("--slurm-args: unclosed double quote");
            i = j;
            inWord = true;
        } else if (c == '\\') {
            if (i + 1 >= text.size()) usageError("--slurm-args: a trailing backslash");
            word += text[++i];
            inWord = true;
        } else {
            word += c;
            inWord = true;
        }
    }
    if (inWord) out.push_back(word);
    return out;
}

namespace {

// Always single-quoted, whatever the string holds: a path stays one word of data in sh.
std::string q(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

// Runs a Slurm client; its output (stdout and stderr), or throws naming the command.
std::string slurmCommand(const std::vector<std::string>& argv, bool mustSucceed,
                         int* exitCode = nullptr) {
    TempFolder tmp("toonkit-slurm");
    ProcessResult r = runProcess(argv, 120, tmp.file("log"));
    std::string text;
    try {
        text = readTextFile(tmp.file("log"));
    } catch (const Error&) {
    }
    if (exitCode)
        *exitCode = r.status == ProcessResult::Status::Ok ? 0 : (r.exitCode ? r.exitCode : 1);
    if (mustSucceed && r.status != ProcessResult::Status::Ok)
        throw Error(
            "--slurm: " + r.describe(argv[0]) +
                (text.empty() ? "" : ": " + text.substr(0, text.find_last_not_of("\n") + 1)),
            ErrorKind::External);
    return text;
}

std::string parseJobId(const std::string& sbatchOutput) {
    std::istringstream ss(sbatchOutput);
    std::string id;
    for (std::string line; std::getline(ss, line);) {
        std::string first = line.substr(0, line.find(';'));
        if (!first.empty() && first.find_first_not_of("0123456789") == std::string::npos)
            id = first;
    }
    if (id.empty())
        throw Error("--slurm: sbatch printed no job id: " + sbatchOutput, ErrorKind::External);
    return id;
}

bool finalState(const std::string& s) {
    static const std::set<std::string> kFinal = {
        "COMPLETED", "FAILED",   "CANCELLED", "TIMEOUT",      "OUT_OF_MEMORY", "NODE_FAIL",
        "BOOT_FAIL", "DEADLINE", "PREEMPTED", "SPECIAL_EXIT", "REVOKED"};
    return kFinal.count(s.substr(0, s.find(' '))) > 0;
}

}  // namespace

std::string slurmTaskScript(const Plan& plan, const SlurmOptions& o, const std::string& runId,
                            int shards) {
    const std::string dir = fs::absolute(o.reportDir).lexically_normal().string();
    std::ostringstream s;
    s << "#!/bin/sh\n"
      << "# One array task of toonkit validate --slurm: shard $SLURM_ARRAY_TASK_ID of " << shards
      << ".\n"
      << "# Written by toonkit; every path in it is single-quoted. Its exit status goes to\n"
      << "# DIR/slurm/task-<I>.exit (with the run's id), so no Slurm accounting is needed to read "
         "it.\n"
      << "dir=" << q(dir) << "\n"
      << "task=\"${SLURM_ARRAY_TASK_ID:?not run as a Slurm array task}\"\n"
      << q(o.toonkitExecutable) << " validate --plan " << q(plan.path)
      << " --report \"$dir\" --shard \"$task/" << shards << "\" --run-id " << q(runId)
      << " --jobs \"${SLURM_CPUS_PER_TASK:-" << plan.cpusPerTask << "}\""
      << (o.force ? " --force" : "") << " >\"$dir/slurm/task-$task.log\" 2>&1\n"
      << "rc=$?\n"
      << "printf '%s %s\\n' \"$rc\" " << q(runId)
      << " >\"$dir/slurm/task-$task.exit.tmp\" && mv -f \"$dir/slurm/task-$task.exit.tmp\" "
         "\"$dir/slurm/task-$task.exit\"\n"
      << "exit \"$rc\"\n";
    return s.str();
}

std::string slurmMergeScript(const SlurmOptions& o) {
    const std::string dir = fs::absolute(o.reportDir).lexically_normal().string();
    std::ostringstream s;
    s << "#!/bin/sh\n"
      << "# The merge job of toonkit validate --slurm (afterany: runs however the tasks ended).\n"
      << "dir=" << q(dir) << "\n"
      << q(o.toonkitExecutable) << " report merge \"$dir\" >\"$dir/slurm/merge.log\" 2>&1\n"
      << "rc=$?\n"
      << "printf '%s\\n' \"$rc\" >\"$dir/slurm/merge.exit.tmp\" && mv -f "
         "\"$dir/slurm/merge.exit.tmp\" \"$dir/slurm/merge.exit\"\n"
      << "exit \"$rc\"\n";
    return s.str();
}

int runPlanOnSlurm(const Plan& planIn, const SlurmOptions& o, std::ostream& out,
                   const std::function<void(const std::string&)>& progress) {
    if (findOnPath("sbatch").empty())
        usageError("--slurm: sbatch is not on PATH (is Slurm installed here?)");
    Plan plan = planIn;
    const int cases = static_cast<int>(plan.cases.size());
    const int shards =
        std::max(1, std::min(plan.shards > 0 ? plan.shards : std::min(cases, 1000), cases));
    assignShards(plan, shards);
    const fs::path dir = fs::absolute(o.reportDir).lexically_normal();
    const fs::path sdir = dir / "slurm";
    fs::create_directories(sdir);
    // What an earlier run left would be read as this run's.
    for (const auto& e : fs::directory_iterator(sdir)) {
        std::string n = e.path().filename().string();
        if (n.rfind("task-", 0) == 0 || n.rfind("merge.", 0) == 0) fs::remove(e.path());
    }
    std::error_code ec;
    fs::remove_all(dir / "shards", ec);
    const std::string runId = freshRunId();
    writePlanRecord(plan, dir.string(), runId, shards);
    const std::string taskScript = (sdir / "task.sh").string(),
                      mergeScript = (sdir / "merge.sh").string();
    writeTextFileAtomically(taskScript, slurmTaskScript(plan, o, runId, shards));
    writeTextFileAtomically(mergeScript, slurmMergeScript(o));

    std::vector<std::string> a = {"sbatch",
                                  "--parsable",
                                  "--job-name=toonkit-validate",
                                  "--array=0-" + std::to_string(shards - 1),
                                  "--cpus-per-task=" + std::to_string(plan.cpusPerTask),
                                  "--output=/dev/null"};
    a.insert(a.end(), o.sbatchArgs.begin(), o.sbatchArgs.end());
    a.push_back(taskScript);
    const std::string arrayId = parseJobId(slurmCommand(a, true));
    out << "slurm array job: " << arrayId << std::endl;
    std::vector<std::string> m = {"sbatch", "--parsable", "--job-name=toonkit-merge",
                                  "--dependency=afterany:" + arrayId, "--output=/dev/null"};
    m.insert(m.end(), o.sbatchArgs.begin(), o.sbatchArgs.end());
    m.push_back(mergeScript);
    const std::string mergeId = parseJobId(slurmCommand(m, true));
    out << "slurm merge job: " << mergeId << std::endl;
    progress(std::to_string(cases) + " cases in " + std::to_string(shards) + " array tasks of " +
             std::to_string(plan.cpusPerTask) + " CPU(s); report in " + dir.string());
    if (!o.wait) {
        out << "not waiting: when the merge job has ended, " << dir.string()
            << "/summary.json holds the verdicts "
            << "(or run: toonkit report merge " << q(dir.string()) << ")" << std::endl;
        return 0;
    }

    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    std::set<int> seen;
    auto lastQueueCheck = Clock::now();
    int goneChecks = 0;
    while (!fs::exists(sdir / "merge.exit")) {
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
        for (int s = 0; s < shards; ++s) {
            if (seen.count(s) || !fs::exists(sdir / ("task-" + std::to_string(s) + ".exit")))
                continue;
            seen.insert(s);
            std::string rc;
            try {
                rc = readTextFile((sdir / ("task-" + std::to_string(s) + ".exit")).string());
            } catch (const Error&) {
            }
            progress("shard " + std::to_string(s) + " of " + std::to_string(shards) +
                     " ended, exit " + rc.substr(0, rc.find_first_of(" \n")) + " (" +
                     std::to_string(seen.size()) + "/" + std::to_string(shards) + ", " +
                     std::to_string(static_cast<int>(
                         std::chrono::duration<double>(Clock::now() - start).count())) +
                     " s)");
        }
        if (Clock::now() - lastQueueCheck < std::chrono::seconds(5)) continue;
        lastQueueCheck = Clock::now();
        // Ended without writing merge.exit (cancelled, or its node failed)? Ask the queue.
        int rc = 0;
        std::string states = slurmCommand(
            {"squeue", "-h", "-t", "all", "-r", "-j", arrayId + "," + mergeId, "-o", "%T"}, false,
            &rc);
        bool running = false;
        std::istringstream ss(states);
        for (std::string line; std::getline(ss, line);)
            if (!line.empty() && !finalState(line)) running = true;
        bool gone = (rc == 0 && !running) ||
                    (rc != 0 && states.find("Invalid job id") != std::string::npos);
        goneChecks = gone ? goneChecks + 1 : 0;
        if (goneChecks >= 2) {
            progress("the Slurm jobs ended without the merge job's status; merging here");
            break;
        }
    }
    MergeResult r = mergePlanReport(dir.string());
    out << mergeResultLines(r, dir.string()) << std::flush;
    return verdictExitStatus(r.verdict);
}

}  // namespace toonkit
