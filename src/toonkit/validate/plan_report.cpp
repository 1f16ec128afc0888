#include "toonkit/validate/plan_report.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/text.h"
#include "toonkit/validate/plan.h"
#include "toonkit/validate/report_html.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace toonkit {

namespace {

std::string fmt(const char* f, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
}

std::string junitXml(const json& summary) {
    std::ostringstream x;
    const json& cases = summary["cases"];
    size_t failures = 0, errors = 0;
    double total = 0;
    for (const auto& c : cases) {
        if (c["verdict"] == "FAILURE") ++failures;
        if (c["verdict"] == "NOT_RUN") ++errors;
        total += c.value("seconds", 0.0);
    }
    x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<testsuites name=\"toonkit validate\" tests=\"" << cases.size() << "\" failures=\""
      << failures << "\" errors=\"" << errors << "\" time=\"" << fmt("%.3f", total) << "\">\n"
      << "  <testsuite name=\""
      << xmlText("toonkit validate " + summary.value("plan", std::string())) << "\" tests=\""
      << cases.size() << "\" failures=\"" << failures << "\" errors=\"" << errors
      << "\" skipped=\"0\" time=\"" << fmt("%.3f", total) << "\">\n";
    for (const auto& c : cases) {
        std::string v = c["verdict"];
        std::string classname =
            "toonkit.validate." + fileNameStem(fileStem(c.value("scene", std::string())), 40);
        x << "    <testcase classname=\"" << xmlText(classname) << "\" name=\""
          << xmlText(c["id"].get<std::string>()) << "\" time=\""
          << fmt("%.3f", c.value("seconds", 0.0)) << "\">\n";
        std::string reason = c.value("reason", std::string());
        if (v == "FAILURE")
            x << "      <failure message=\"" << xmlText(reason.substr(0, reason.find('\n')))
              << "\" type=\"FAILURE\">" << xmlText(reason) << "</failure>\n";
        else if (v == "NOT_RUN")
            x << "      <error message=\"" << xmlText(reason) << "\" type=\"NOT_RUN\"/>\n";
        x << "      <system-out>"
          << xmlText("verdict " + v + (c.value("reused", false) ? " (reused from the cache)" : "") +
                     "; scene " + c.value("scene", std::string()) + "; material " +
                     c.value("material", std::string()) + "; report " +
                     c.value("report", std::string()))
          << "</system-out>\n    </testcase>\n";
    }
    x << "  </testsuite>\n</testsuites>\n";
    return x.str();
}

std::string indexHtml(const json& summary, const fs::path& dir) {
    std::ostringstream h;
    std::string verdict = summary["verdict"];
    const json& counts = summary["counts"];
    h << "<h1>toonkit validate plan <span class=\"verdict " << htmlText(verdict) << "\">"
      << htmlText(verdict) << "</span></h1>\n<p>Plan <code>"
      << htmlText(summary.value("plan", std::string())) << "</code>, run <code>"
      << htmlText(summary.value("run", std::string())) << "</code>: " << summary["cases"].size()
      << " cases, " << counts.value("PASS", 0) << " passed, " << counts.value("WARNING", 0)
      << " warnings, " << counts.value("FAILURE", 0) << " failed, " << counts.value("NOT_RUN", 0)
      << " not run; " << summary.value("reused", 0) << " reused from the cache.</p>\n";
    std::vector<json> order(summary["cases"].begin(), summary["cases"].end());
    std::stable_sort(order.begin(), order.end(), [](const json& a, const json& b) {
        return verdictRank(a["verdict"].get<std::string>()) >
               verdictRank(b["verdict"].get<std::string>());
    });
    h << "<table><tr><th>case</th><th>verdict</th><th>scene</th><th>material</th><th>size</"
         "th><th>images</th>"
      << "<th>figures (toonkit vs …)</th><th>time</th></tr>\n";
    for (const auto& c : order) {
        std::string v = c["verdict"], id = c["id"];
        // Ids are made of [A-Za-z0-9_.x-] by construction; escaped all the same.
        std::string base = "cases/" + htmlText(id) + "/";
        bool have = v != "NOT_RUN" && fs::exists(dir / "cases" / id / "index.html");
        h << "<tr><td>" << (have ? "<a href=\"" + base + "index.html\">" : std::string())
          << "<code>" << htmlText(id) << "</code>" << (have ? "</a>" : "")
          << "</td><td><span class=\"verdict " << htmlText(v) << "\">" << htmlText(v) << "</span>"
          << (c.value("reused", false) ? "<br><small>reused</small>" : "") << "</td><td>"
          << htmlText(c.value("scene", std::string())) << "</td><td>"
          << htmlText(c.value("material", std::string())) << "</td><td>" << c.value("width", 0)
          << "×" << c.value("height", 0) << "</td><td>";
        if (v != "NOT_RUN") {
            if (fs::exists(dir / "cases" / id / "toonkit.png"))
                h << "<figure><img src=\"" << base
                  << "toonkit.png\" alt=\"toonkit\"><figcaption>toonkit</figcaption></figure>";
            for (const auto& p : c.value("pairs", json::array())) {
                std::string img = p.value("image", std::string());
                if (img.empty() || !fs::exists(dir / "cases" / id / img)) continue;
                h << "<figure><img src=\"" << base << htmlText(img) << "\" alt=\""
                  << htmlText(p.value("renderer", std::string())) << "\"><figcaption>"
                  << htmlText(p.value("renderer", std::string())) << "</figcaption></figure>";
            }
        }
        if (!have && v != "NOT_RUN" && fs::exists(dir / "cases" / id / "log.txt"))
            h << "<a href=\"" << base << "log.txt\">log</a>";
        h << "</td><td>";
        for (const auto& p : c.value("pairs", json::array())) {
            h << htmlText(p.value("renderer", std::string())) << ": "
              << htmlText(p.value("verdict", std::string()));
            if (p.contains("mean_abs"))
                h << ", mean " << fmt("%.3f", p["mean_abs"].get<double>()) << "/255";
            if (p.contains("differing_percent"))
                h << ", differing " << fmt("%.3f", p["differing_percent"].get<double>()) << "%";
            h << "<br>";
        }
        std::string reason = c.value("reason", std::string());
        if (!reason.empty() && v != "PASS")
            h << "<div class=\"why\">" << htmlText(reason) << "</div>";
        h << "</td><td>" << fmt("%.1f s", c.value("seconds", 0.0)) << "</td></tr>\n";
    }
    h << "</table>\n";
    if (summary.contains("shards")) {
        h << "<h2>Shards</h2><table><tr><th>shard</th><th>state</th><th>exit "
             "status</th><th>cases</th></tr>\n";
        for (const auto& s : summary["shards"])
            h << "<tr><td>" << s.value("shard", 0) << " of " << summary.value("shard_count", 1)
              << "</td><td>" << htmlText(s.value("state", std::string())) << "</td><td>"
              << (s.contains("exit") ? std::to_string(s["exit"].get<int>()) : std::string("—"))
              << "</td><td>" << s.value("cases", 0) << "</td></tr>\n";
        h << "</table>\n";
    }
    h << "<p style=\"color:#777\">Written by toonkit report merge; summary.json and junit.xml "
         "beside this page hold the same verdicts.</p>\n";
    return fillReportTemplate(
        "plan.html", "toonkit validate plan: " + summary.value("plan", std::string()), h.str());
}

}  // namespace

std::string mergeResultLines(const MergeResult& r, const std::string& reportDir) {
    return "merged: " + std::to_string(r.cases) + " cases, " + std::to_string(r.pass) + " PASS, " +
           std::to_string(r.warning) + " WARNING, " + std::to_string(r.failure) + " FAILURE, " +
           std::to_string(r.notRun) + " NOT_RUN, " + std::to_string(r.reused) +
           " reused\nreport: " + (fs::path(reportDir) / "index.html").string() +
           " (and summary.json, junit.xml)\n" + r.verdict + "\n";
}

MergeResult mergePlanReport(const std::string& reportDir) {
    const fs::path dir = fs::absolute(reportDir).lexically_normal();
    const std::string planRecord = (dir / "plan.json").string();
    if (!fs::exists(planRecord))
        fail(planRecord,
             "no such file: not a plan's report folder (toonkit validate --plan writes it)");
    json plan;
    try {
        plan = json::parse(readTextFile(planRecord));
    } catch (const json::parse_error& e) {
        fail(planRecord, std::string("not valid JSON: ") + e.what());
    }
    if (!plan.is_object() || !plan.contains("cases") || !plan["cases"].is_array() ||
        !plan.contains("run"))
        fail(planRecord, "not a plan record (no 'cases' or 'run')");
    const std::string run = plan["run"];
    const int shardCount = plan.value("shards", 1);

    MergeResult m;
    m.verdict = "PASS";
    json cases = json::array();
    std::map<int, int> casesPerShard;
    for (const auto& pc : plan["cases"]) {
        std::string id = pc.value("id", std::string());
        if (id.empty() || id.find('/') != std::string::npos || id == "." || id == "..")
            fail(planRecord, "a case without a usable id");
        int shard = pc.value("shard", 0);
        ++casesPerShard[shard];
        json c = {{"id", id},
                  {"scene", pc.value("scene", std::string())},
                  {"material", pc.value("material", std::string())},
                  {"width", pc.value("width", 0)},
                  {"height", pc.value("height", 0)},
                  {"renderers", pc.value("renderers", json::array())},
                  {"shard", shard},
                  {"verdict", "NOT_RUN"},
                  {"reused", false},
                  {"seconds", 0.0},
                  {"pairs", json::array()}};
        const fs::path rec = dir / "cases" / id / "case.json";
        json r;
        bool have = false;
        if (fs::exists(rec)) {
            try {
                r = json::parse(readTextFile(rec.string()));
                have = r.is_object() && r.value("run", std::string()) == run;
            } catch (const std::exception&) {
            }
        }
        if (have) {
            c["verdict"] = r.value("verdict", std::string("FAILURE"));
            if (verdictRank(c["verdict"]) == 3 && c["verdict"] != "FAILURE")
                c["verdict"] = "FAILURE";
            c["reused"] = r.value("reused", false);
            c["seconds"] = r.value("seconds", 0.0);
            c["pairs"] = r.value("pairs", json::array());
            c["reason"] = r.value("reason", std::string());
            c["report"] = "cases/" + id + "/index.html";
        } else {
            c["reason"] = "no result of this run: shard " + std::to_string(shard) + " of " +
                          std::to_string(shardCount) +
                          " did not run this case or did not finish it";
        }
        std::string v = c["verdict"];
        if (verdictRank(v) > verdictRank(m.verdict)) m.verdict = v;
        ++m.cases;
        if (v == "PASS")
            ++m.pass;
        else if (v == "WARNING")
            ++m.warning;
        else if (v == "NOT_RUN")
            ++m.notRun;
        else
            ++m.failure;
        if (c["reused"].get<bool>()) ++m.reused;
        cases.push_back(c);
    }
    if (cases.empty()) m.verdict = "NOT_RUN";

    json shards = json::array();
    for (int s = 0; s < shardCount; ++s) {
        json e = {{"shard", s}, {"cases", casesPerShard[s]}, {"state", "missing"}};
        const fs::path rec =
            dir / "shards" / (std::to_string(s) + "-of-" + std::to_string(shardCount) + ".json");
        try {
            if (fs::exists(rec) &&
                json::parse(readTextFile(rec.string())).value("run", std::string()) == run)
                e["state"] = "finished";
        } catch (const std::exception&) {
        }
        const fs::path exitFile = dir / "slurm" / ("task-" + std::to_string(s) + ".exit");
        if (fs::exists(exitFile)) {
            try {
                // "<exit status> <run id>", written by the task's batch script; another run's is
                // not this one's.
                std::istringstream ss(readTextFile(exitFile.string()));
                int code = 0;
                std::string id;
                if (ss >> code >> id && id == run) e["exit"] = code;
            } catch (const std::exception&) {
            }
        }
        shards.push_back(e);
    }

    json summary = {
        {"plan", plan.value("plan", std::string())},
        {"run", run},
        {"verdict", m.verdict},
        {"counts",
         {{"PASS", m.pass}, {"WARNING", m.warning}, {"FAILURE", m.failure}, {"NOT_RUN", m.notRun}}},
        {"reused", m.reused},
        {"shard_count", shardCount},
        {"cases", cases},
        {"shards", shards}};
    writeTextFileAtomically((dir / "summary.json").string(),
                            summary.dump(2, ' ', false, json::error_handler_t::replace) + "\n");
    writeTextFileAtomically((dir / "junit.xml").string(), junitXml(summary));
    writeTextFileAtomically((dir / "index.html").string(), indexHtml(summary, dir));
    return m;
}

}  // namespace toonkit
