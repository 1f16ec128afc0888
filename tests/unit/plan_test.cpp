// Validation plans (issue 19): expansion, stable ids, shards, the escaping of what they write,
// and --slurm-args splitting. Running cases is covered by tests/e2e/plan.sh.
#include "toonkit/validate/plan.h"

#include <gtest/gtest.h>

#include <fstream>

#include "test_paths.h"
#include "toonkit/util/error.h"
#include "toonkit/util/text.h"
#include "toonkit/validate/plan_report.h"
#include "toonkit/validate/slurm.h"

using namespace toonkit;

namespace {
std::string writePlan(const std::filesystem::path& dir, const std::string& text) {
    std::filesystem::create_directories(dir);
    std::ofstream((dir / "plan.json").string()) << text;
    return (dir / "plan.json").string();
}
const char* kPlan =
    R"({"scenes": ["a.gltf", "b/c.glb"], "materials": ["m1.json", ["Ball=m2.mat", "m3.json"]],
                        "renderers": ["toonkit", "pov"], "width": 64, "height": 48})";
}  // namespace

TEST(Plan, ProductIsScenesTimesMaterialsWithPathsRelativeToThePlan) {
    TempDir t;
    Plan p = loadPlan(writePlan(t.path, kPlan));
    ASSERT_EQ(p.cases.size(), 4u);
    EXPECT_EQ(p.cases[0].scene, (t.path / "a.gltf").string());
    EXPECT_EQ(p.cases[0].materialArgs, std::vector<std::string>{(t.path / "m1.json").string()});
    EXPECT_EQ(p.cases[1].materialArgs,
              (std::vector<std::string>{"Ball=" + (t.path / "m2.mat").string(),
                                        (t.path / "m3.json").string()}));
    EXPECT_EQ(p.cases[3].scene, (t.path / "b/c.glb").string());
    EXPECT_EQ(p.cases[2].width, 64);
    EXPECT_EQ(p.cases[2].renderers, (std::vector<std::string>{"toonkit", "pov"}));
}

TEST(Plan, IdsAreReadableAndTheSameWhereverThePlanIs) {
    TempDir t;
    Plan a = loadPlan(writePlan(t.path / "one", kPlan));
    Plan b = loadPlan(writePlan(t.path / "two" / "deeper", kPlan));
    ASSERT_EQ(a.cases.size(), b.cases.size());
    for (size_t i = 0; i < a.cases.size(); ++i) EXPECT_EQ(a.cases[i].id, b.cases[i].id);
    EXPECT_EQ(a.cases[0].id.rfind("a.m1.64x48.tp-", 0), 0u) << a.cases[0].id;
    for (const auto& c : a.cases)
        EXPECT_EQ(c.id.find_first_not_of(
                      "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-"),
                  std::string::npos);
}

TEST(Plan, ACaseOverridesThePlansOptions) {
    TempDir t;
    Plan p = loadPlan(writePlan(t.path, R"({"width": 10, "height": 20, "renderers": ["pov"],
        "cases": [{"scene": "s.gltf"}, {"scene": "s.gltf", "width": 30, "thresholds": {"pov": {"fail_mean_abs": 0}}}]})"));
    ASSERT_EQ(p.cases.size(), 2u);
    EXPECT_EQ(p.cases[0].width, 10);
    EXPECT_EQ(p.cases[1].width, 30);
    EXPECT_EQ(p.cases[1].height, 20);
    EXPECT_NE(p.cases[0].id, p.cases[1].id);
}

TEST(Plan, ErrorsNameTheFileAndTheKey) {
    TempDir t;
    auto message = [&](const std::string& text) {
        try {
            loadPlan(writePlan(t.path, text));
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(message(R"({"scenes": ["a.gltf"], "width": 0})")
                  .find("plan.json: width: must be a whole number"),
              std::string::npos);
    EXPECT_NE(message(R"({"cases": [{"scene": "a.gltf", "colour": 1}]})")
                  .find("plan.json: cases[0].colour: unknown key"),
              std::string::npos);
    EXPECT_NE(message(R"({"scenes": ["a.gltf"], "thresholds": {"pov": {"fail_meen_abs": 1}}})")
                  .find("unknown threshold 'fail_meen_abs'"),
              std::string::npos);
    EXPECT_NE(message(R"({"materials": ["m.json"]})").find("plan.json: "), std::string::npos);
    EXPECT_NE(message("[1, 2").find("plan.json: not valid JSON"), std::string::npos);
}

TEST(Plan, ShardsAreCaseIndexModuloN) {
    TempDir t;
    Plan p = loadPlan(writePlan(t.path, kPlan));
    assignShards(p, 3);
    EXPECT_EQ(p.cases[0].shard, 0);
    EXPECT_EQ(p.cases[1].shard, 1);
    EXPECT_EQ(p.cases[2].shard, 2);
    EXPECT_EQ(p.cases[3].shard, 0);
}

TEST(PlanReport, XmlEscapeLeavesNoMarkupAndNoControlCharacters) {
    EXPECT_EQ(xmlText("a<b>&\"c'\x01\n"), "a&lt;b&gt;&amp;&quot;c&apos;?&#10;");
    EXPECT_EQ(htmlText("<script>'\"&"), "&lt;script&gt;&#39;&quot;&amp;");
}

TEST(PlanReport, VerdictsOrderAndExitStatus) {
    EXPECT_LT(verdictRank("PASS"), verdictRank("WARNING"));
    EXPECT_LT(verdictRank("WARNING"), verdictRank("NOT_RUN"));
    EXPECT_LT(verdictRank("NOT_RUN"), verdictRank("FAILURE"));
    EXPECT_EQ(verdictExitStatus("WARNING"), 0);
    EXPECT_EQ(verdictExitStatus("NOT_RUN"), 1);
}

TEST(Slurm, ArgsAreSplitAsAShellWouldWithoutExpansion) {
    EXPECT_EQ(splitShellWords("--partition=render  --time=1:00 "),
              (std::vector<std::string>{"--partition=render", "--time=1:00"}));
    EXPECT_EQ(splitShellWords(R"(--comment='a b' --x="c \"d\" $HOME" e\ f)"),
              (std::vector<std::string>{"--comment=a b", "--x=c \"d\" $HOME", "e f"}));
    EXPECT_THROW(splitShellWords("--comment='open"), Error);
}

TEST(Slurm, ScriptsQuoteEveryPath) {
    TempDir t;
    Plan p = loadPlan(writePlan(t.path / "it's $HOME; rm -rf x", kPlan));
    SlurmOptions o;
    o.reportDir = (t.path / "re`port` \"dir\"").string();
    o.toonkitExecutable = "/opt/tool kit/toonkit";
    std::string task = slurmTaskScript(p, o, "run-1", 4);
    EXPECT_NE(task.find("'/opt/tool kit/toonkit' validate --plan '"), std::string::npos) << task;
    EXPECT_NE(task.find("it'\\''s $HOME; rm -rf x/plan.json'"), std::string::npos) << task;
    EXPECT_NE(task.find("dir='" + (t.path / "re`port` \"dir\"").string() + "'"), std::string::npos)
        << task;
    EXPECT_NE(task.find("--shard \"$task/4\""), std::string::npos);
    std::string merge = slurmMergeScript(o);
    EXPECT_NE(merge.find("'/opt/tool kit/toonkit' report merge \"$dir\""), std::string::npos)
        << merge;
}
